site_name: wheelrail-jax
site_description: Differentiable Hertzian and non-Hertzian wheel-rail contact mechanics in JAX
repo_url: ""
docs_dir: docs
strict: true
theme:
  name: mkdocs
nav:
  - Home: index.md
  - Concepts: concepts.md
  - Conventions: conventions.md
  - Command line:
      - Overview: cli/index.md
      - wheelrail geometry: cli/geometry.md
      - wheelrail static: cli/static.md
      - wheelrail creep: cli/creep.md
      - wheelrail tables: cli/tables.md
      - wheelrail demo: cli/demo.md
      - wheelrail simulate: cli/simulate.md
      - wheelrail calibrate: cli/calibrate.md
      - wheelrail sweep: cli/sweep.md
  - How-to:
      - Add a profile: howto/profile.md
      - Add a track: howto/track.md
      - Add a vehicle model: howto/vehicle.md
      - Add a KBTNH table: howto/kbtnh-table.md
  - Notebooks: notebooks.md
  - Reproduction of the paper: reproduction/index.md
  - Python API:
      - Overview: api/index.md
      - profiles: api/profiles.md
      - track: api/track.md
      - geometry and detection: api/geometry.md
      - rigid: api/rigid.md
      - patch: api/patch.md
      - normal: api/normal.md
      - creepage and tangential: api/tangential.md
      - rolling: api/rolling.md
      - tables: api/tables.md
      - contact: api/contact.md
      - materials, compilation, diagnostics: api/misc.md
      - simulate: api/simulate.md
      - multibody: api/multibody.md
      - calibrate: api/calibrate.md
      - sweep: api/sweep.md
hooks:
  - docs/_hooks.py
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_submodules: false
            members_order: source
            heading_level: 2
            show_signature_annotations: false
            separate_signature: true
            merge_init_into_class: true
            filters: ["!^_"]
markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - tables
  - fenced_code
exclude_docs: |
  _hooks.py
