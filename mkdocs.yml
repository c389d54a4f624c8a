# The documentation site: `mkdocs build --strict` (CI, tests/test_docs.py) or `mkdocs serve`;
# needs the docs extra (pip install -e ".[docs]"). The API reference is generated from the
# docstrings by mkdocstrings; a broken reference or link fails the strict build.
site_name: uamqp
site_description: Whole-body inverse kinematics of aerial manipulators, on Pinocchio
repo_url: https://github.com/uamqp/uamqp
edit_uri: ""
docs_dir: docs
strict: true

theme:
  name: material
  features: [navigation.sections, navigation.top, content.code.copy]

markdown_extensions:
  - admonition
  - tables
  - toc: {permalink: true}
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.arithmatex: {generic: true}

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

hooks:
  - docs_hooks.py   # the docstrings' Sphinx roles (:class:`~a.B`) as cross-references

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options: {warn_unknown_params: false, warn_missing_types: false}
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2

nav:
  - Home: index.md
  - Tasks:
      - Run a paper case: guide/paper_case.md
      - Your URDF robot: guide/urdf_robot.md
      - The QP with limits: guide/qp_limits.md
      - Your own control loop: guide/own_loop.md
      - Sweeps: guide/sweeps.md
  - Background:
      - Conventions: conventions.md
      - The methods: methods.md
      - The QP: qp.md
      - Spatial robots: spatial.md
      - Actuators: actuators.md
      - Closed loop: closed_loop.md
      - Robustness sweeps: sweeps.md
      - Reproduction: reproduction.md
      - Benchmarks: benchmarks.md
      - Compiled step: compiled-step.md
      - QP comparisons:
          - 3-DOF, same task: qp_results/qp_3dof_same_task/comparison.md
          - 4-DOF, zero torque: qp_results/qp_4dof_zero_torque/comparison.md
          - EGJ past a limit: qp_results/qp_egj_limits_3dof/comparison.md
          - Load and limits: qp_results/qp_load_limits/comparison.md
  - API reference:
      - uamqp: api/uamqp.md
      - Methods and registry: api/methods.md
      - Core: api/core.md
      - QP: api/qp.md
      - Robot: api/robot.md
      - Scenarios: api/scenarios.md
      - Simulation: api/simulation.md
      - Reports: api/reports.md
