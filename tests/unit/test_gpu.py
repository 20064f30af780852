"""The GPU path without a GPU where possible: the CUDA kernels are generated from the same lbmpy description as
the CPU ones (statement for statement), they and the immersed-boundary kernels compile with NVRTC (no device
needed; skipped without cupy), and ``backend=gpu`` without cupy or a device is a one-line error. The runs on a
device are in ``benchmarks/gpu_check.sh`` and in the tests at the end (skipped without a device)."""
from __future__ import annotations

import itertools
import re

import numpy as np
import pytest

from softprop.errors import ParameterError
from softprop.lbm.channel import COLLISIONS, PRECISIONS, STREAMING, kernel_sources
from softprop.lbm.gpu import ib_source


def _statements(code: str) -> list[str]:
    """The per-cell statements of a kernel, without the loop or thread-index scaffolding."""
    code = code[code.index("{"):]
    out = []
    for st in code.split(";"):
        st = re.sub(r"\s+", " ", st).strip()
        if "=" in st and "int64_t ctr_" not in st:
            out.append(st.rsplit("{", 1)[-1].strip("} "))
    return out


def _bounds(code: str) -> list[str]:
    return sorted(set(re.findall(r"ctr_\d < -?\d+LL", code)))


@pytest.mark.parametrize("collision,streaming,precision", list(itertools.product(COLLISIONS, STREAMING, PRECISIONS)))
def test_cuda_kernels_are_the_cpu_kernel_description(collision, streaming, precision):
    cuda = kernel_sources((8, 6, 8), 1.5, collision, streaming, precision, target="gpu")
    cpu = kernel_sources((8, 6, 8), 1.5, collision, streaming, precision, target="cpu")
    assert cuda.keys() == cpu.keys() == ({"EVEN", "ODD"} if streaming == "aa" else {"BOTH"})
    for ts in cuda:
        assert '__global__ void kernel' in cuda[ts] and 'extern "C"' in cuda[ts]
        sig = re.search(r"void kernel \(([^)]*)\)", cpu[ts]).group(1)
        assert sig in cuda[ts]  # the same fields, types and body-force parameter
        body = _statements(cpu[ts])
        assert len(body) > 50 and _statements(cuda[ts]) == body
        assert _bounds(cuda[ts]) == _bounds(cpu[ts])  # the same cells: guard = loop ranges
    with pytest.raises(ParameterError, match="target"):
        kernel_sources((8, 6, 8), target="tpu")


def _nvrtc():
    try:
        from cupy_backends.cuda.libs import nvrtc
    except ImportError:
        pytest.skip("cupy is not installed (pip install 'softprop[gpu]'): the NVRTC compile check needs it")
    return nvrtc


def _compile(nvrtc, source: str, options: list[str]) -> None:
    prog = nvrtc.createProgram(source, "k.cu", [], [])
    try:
        nvrtc.compileProgram(prog, ["-arch=compute_90", "-std=c++17", *options])
    except Exception:
        raise AssertionError(nvrtc.getProgramLog(prog)) from None
    assert nvrtc.getPTX(prog)


@pytest.mark.parametrize("precision", sorted(PRECISIONS))
def test_cuda_sources_compile_with_nvrtc(precision):
    """NVRTC needs no device: the generated update kernels and the IB kernels compile for sm_90."""
    nvrtc = _nvrtc()
    from pathlib import Path

    import cupy
    from pystencils.include import get_pystencils_include_path

    cccl = Path(cupy.__file__).parent / "_core" / "include" / "cupy" / "_cccl" / "libcudacxx"
    opts = ["-w", "-I" + get_pystencils_include_path(), "-I" + str(cccl)]
    # the CUDA runtime headers (cuda_fp16.h): the toolkit's, or those of the nvidia-cuda-runtime wheel
    import importlib.util

    spec = importlib.util.find_spec("nvidia.cuda_runtime")
    for d in [*(spec.submodule_search_locations or [] if spec else []), "/usr/local/cuda"]:
        if (Path(d) / "include" / "cuda_fp16.h").exists():
            opts.append("-I" + str(Path(d) / "include"))
            break
    for code in kernel_sources((8, 6, 8), 2.0, "trt", "aa", precision, target="gpu").values():
        _compile(nvrtc, code, opts)
    _compile(nvrtc, ib_source(PRECISIONS[precision]), [])


def _device_present() -> bool:
    try:
        import cupy

        return cupy.cuda.runtime.getDeviceCount() > 0
    except Exception:
        return False


@pytest.mark.skipif(_device_present(), reason="a CUDA device is present: the refusal does not apply")
def test_gpu_backend_without_cupy_or_device_is_a_one_line_error():
    from softprop.api import run

    with pytest.raises(ParameterError, match="backend.*(cupy|device)"):
        run("rbc", {"preset": "quick", "Sx": 16, "ny": 12, "Sz": 16, "r0": 3.0, "subdivisions": 1, "periods": 1,
                    "T1": 10, "backend": "gpu"})
    from softprop.lbm.channel import ChannelConfig

    with pytest.raises(ParameterError, match="threads"):
        ChannelConfig(target="gpu", threads=2)


needs_device = pytest.mark.skipif(not _device_present(), reason="no CUDA device on this machine")


@needs_device
@pytest.mark.parametrize("streaming,precision", [("aa", "double"), ("pull", "double"), ("aa", "single")])
def test_gpu_channel_is_the_cpu_channel(streaming, precision):
    """The same random force field and body force, 31 steps: GPU = CPU to round-off."""
    from softprop.lbm.channel import Channel, ChannelConfig

    f = 1e-5 * np.random.default_rng(2).standard_normal((12, 10, 8, 3))
    out = []
    for target in ("cpu", "gpu"):
        ch = Channel(ChannelConfig(Sx=12, ny=10, Sz=8, tau=1.3, collision="trt", streaming=streaming,
                                   precision=precision, target=target))
        ch.body_force = 1e-5
        ch.force[...] = ch.xp.asarray(f.astype(ch.force.dtype))
        ch.step(31)
        ch.shift_x(3)
        ch.step(4)
        out.append(np.asarray(ch.velocity.get() if target == "gpu" else ch.velocity))
    tol = 1e-12 if precision == "double" else 1e-5
    assert np.abs(out[1] - out[0]).max() <= tol * np.abs(out[0]).max()


@needs_device
def test_gpu_immersed_boundary_is_the_cpu_one():
    import cupy

    from softprop.lbm.ibm import ImmersedBoundary

    rng = np.random.default_rng(5)
    ib = ImmersedBoundary(10)
    X = np.vstack([rng.uniform(-20, 20, 300), rng.uniform(-4.8, 4.8, 300), rng.uniform(-20, 20, 300)])
    F = rng.normal(size=X.shape)
    host = np.zeros((12, 10, 8, 3))
    dev = cupy.zeros((14, 12, 10, 3))[1:-1, 1:-1, 1:-1]  # an interior view, as the channel's fields are
    sup = ib.support(X, host.shape)
    ib.spread(F, X, host, support=sup)
    ib.spread(F, X, dev, support=sup)
    assert np.allclose(dev.get(), host, rtol=1e-12, atol=1e-14)
    u = rng.normal(size=host.shape)
    dev[...] = cupy.asarray(u)
    assert np.allclose(ib.interpolate(dev, X, support=sup), ib.interpolate(u, X, support=sup), rtol=1e-12)
    on_support = host != 0
    ib.clear(None, dev, support=sup)
    d = dev.get()
    assert not d[on_support].any() and np.array_equal(d[~on_support], u[~on_support])


@needs_device
def test_gpu_poiseuille_second_order():
    """The steady Poiseuille profile on the device: the CPU's errors and observed order 2."""
    import math

    from softprop.lbm.channel import Channel, ChannelConfig, poiseuille_force

    def err(ny):
        cfg = ChannelConfig(Sx=2, ny=ny, Sz=2, tau=1.0, target="gpu")
        ch = Channel(cfg)
        f = poiseuille_force(1e-3, cfg.w, cfg.eta)
        ch.set_body_force(f)
        ch.step(int(8.0 * cfg.w**2 / cfg.nu))
        u = ch.velocity[0, :, 0, 0].get()
        exact = f / (2 * cfg.eta) * (cfg.w**2 - ch.y**2)
        return float(np.abs(u - exact).max() / exact.max())

    e = [err(n) for n in (12, 24, 48)]
    orders = [math.log2(e[i] / e[i + 1]) for i in range(2)]
    assert all(abs(o - 2.0) < 0.1 for o in orders), (e, orders)


@needs_device
def test_gpu_rbc_point_is_the_cpu_point():
    """One short walled RBC run (42 nodes, 1 period) on the device and on the CPU: the same step to 1e-9."""
    from softprop.api import run

    p = {"preset": "quick", "Sx": 16, "ny": 12, "Sz": 16, "r0": 3.0, "subdivisions": 1, "periods": 1,
         "T1_over_tR": 0.5, "collision": "trt", "tau": 1.5}
    cpu = run("rbc", {**p, "backend": "cpu"})
    gpu = run("rbc", {**p, "backend": "gpu"})
    assert gpu["dx"][0] == pytest.approx(cpu["dx"][0], rel=1e-9, abs=1e-12)
    assert gpu["v_over_u"] == pytest.approx(cpu["v_over_u"], rel=1e-9)


def test_cupy_without_a_driver_leaves_the_cpu_path_working(monkeypatch):
    """cupy installed but no usable driver (a GPU cluster's login node): CPU channels still build (pystencils
    would otherwise query cupy for devices and fail), and asking for the GPU is a one-line error."""
    import sys
    import types

    def no_driver():
        raise RuntimeError("cudaErrorInsufficientDriver: CUDA driver version is insufficient")

    runtime = types.SimpleNamespace(getDeviceCount=no_driver, is_hip=False)
    cuda = types.ModuleType("cupy.cuda")
    cuda.runtime = runtime
    cupy = types.ModuleType("cupy")
    cupy.cuda = cuda
    monkeypatch.setitem(sys.modules, "cupy", cupy)
    monkeypatch.setitem(sys.modules, "cupy.cuda", cuda)
    monkeypatch.setitem(sys.modules, "cupy.cuda.runtime", runtime)
    from softprop.lbm.channel import Channel, ChannelConfig, gpu_array_module

    ch = Channel(ChannelConfig(Sx=4, ny=4, Sz=4))
    ch.step(2)
    with pytest.raises(ParameterError, match="backend: gpu: no usable CUDA device"):
        gpu_array_module("backend")
