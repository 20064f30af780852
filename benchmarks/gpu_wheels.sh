#!/usr/bin/env bash
# Download, here (where pip reaches an index), the wheels that the GPU machine's image lacks for softprop, into
# .whl/ (ignored by git): the device has numpy, scipy, numba, h5py, matplotlib, typer, rich, sympy, pytest,
# hypothesis and cupy-cuda13x, but not lbmpy, pystencils, pydantic, pint, meshio (docs/gpu.md).
# Then carry .whl with the device command, which runs benchmarks/gpu_check.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
grep -qx '/.whl/' .git/info/exclude 2>/dev/null || echo '/.whl/' >> .git/info/exclude
mkdir -p .whl
plat=(--platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64
      --platform manylinux2014_x86_64)
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp "${plat[@]}" -d .whl \
    lbmpy==2.1.1 pystencils==2.1 pydantic==2.14.4 pydantic_core==2.50.5 annotated-types==0.8.0 \
    typing-inspection==0.4.5 appdirs==1.4.4 fasteners==0.20 Pint==0.26.2 flexcache==0.3 flexparser==0.4 \
    platformdirs==4.15.0 meshio==5.3.5
du -sh .whl
