# The documentation site: `mkdocs serve` (then http://127.0.0.1:8000), `mkdocs build --strict` (into site/).
# Needs the test extra: pip install '.[test]'. The CLI and scenario-key references are generated at build
# time by scripts/docs_hooks.py; the Python API reference is read from the docstrings by mkdocstrings.
site_name: uneven
site_description: Humanoid balance on uneven ground by inertial-coupling (reaction null-space) control
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

hooks:
  - scripts/docs_hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_root_heading: true
            show_source: false
            members_order: source
            separate_signature: true
            show_signature_annotations: true
            merge_init_into_class: true

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - Your own robot from a URDF: tutorials/own-robot.md
      - Compare controllers: tutorials/compare.md
      - Your own controller: tutorials/own-controller.md
      - The optimal-control bound: tutorials/bound.md
      - Disturbances: tutorials/disturbances.md
      - Your own controller: tutorials/own-controller.md
      - A whole humanoid in 3D: tutorials/humanoid-3d.md
  - Guide:
      - Scenarios, robots and settings: guide/scenarios.md
      - Real robots from URDF: guide/real-robots.md
      - Whole robots in 3D: guide/spatial.md
      - Real contact (MuJoCo): guide/validation.md
      - Sweeps: guide/sweeps.md
      - Disturbances: guide/disturbances.md
      - Controllers: guide/controllers.md
      - The recoverable set: guide/bound.md
      - Python API: guide/python-api.md
      - Outputs, failures, exit codes: guide/outputs.md
      - Input limits: limits.md
  - Method: method.md
  - Benchmarks: benchmarks.md
  - Reference:
      - Command line: reference/cli.md
      - Scenario keys: reference/keys.md
      - Python API: reference/api.md
  - Examples: examples.md
  - Code layout: layout.md
  - Citing and versions: citing.md
