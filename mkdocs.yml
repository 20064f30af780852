# The documentation site: `mkdocs build --strict` (pip install -e '.[docs]'; tests/unit/test_docs_site.py builds it
# on every test run, so a broken page, link or docstring reference fails the suite). `mkdocs serve` to read it.
site_name: softprop
site_description: Soft particles in zero-mean oscillating microchannel flows - deformation-driven propulsion and sorting
docs_dir: docs
# the griffe extension of the API reference is build code, not a page
exclude_docs: |
  griffe_softprop.py
repo_name: softprop
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - docs/griffe_softprop.py:SoftpropDocstrings
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_symbol_type_heading: true
            members_order: source
            heading_level: 2
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: true

validation:
  omitted_files: info
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Units: units.md
  - The physics: physics.md
  - Using softprop:
      - Sorting planner: sorting.md
      - Waveform design: design.md
      - Periodic orbits: orbit.md
      - Sweeps and clusters: cluster.md
      - Reliability: reliability.md
      - Output files and results: output.md
  - Models and engines:
      - Membranes: membranes.md
      - Minimal-model theory: theory_minimal_model.md
      - Lattice Boltzmann: lbm.md
      - Lattice Boltzmann study log: lbm-log.md
      - Slit Stokes engine: slit.md
      - Boundary-integral core: bim.md
      - Walled study tables (generated): walled-tables.md
  - Results:
      - Gallery: gallery.md
      - Deviations from the paper: deviations.md
  - Development:
      - Architecture: architecture.md
      - Decisions: decisions.md
      - Performance: performance.md
      - Performance study log: performance-log.md
  - API reference:
      - reference/index.md
      - Command line: reference/cli.md
      - Keys of every model: reference/keys.md
      - Running models: reference/api.md
      - Engines: reference/engines.md
      - Configuration: reference/config.md
      - Sorting and design: reference/sorting.md
      - Units and lattice units: reference/units.md
      - Kernels: reference/kernels.md
      - Sweeps: reference/sweep.md
