# The documentation site: .venv/bin/mkdocs build --strict  (writes site/; setup.sh installs
# the docs extra). Scene reference, effects table and gallery page are generated at build
# time from the code (docs/hooks.py, docs/gen_reference.py).
site_name: evolver_wrap
site_description: Viscous-froth simulations of flowing two-dimensional foams, dry and wet, driven through Surface Evolver
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  *.py
  figures/*.csv
  stability_table.md
hooks:
  - docs/hooks.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            members_order: source
            show_root_heading: true
            heading_level: 2
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Scenes:
      - Scene kinds: foams.md
      - Scene reference: reference/scene.md
      - Gallery: gallery.md
  - The model and its numerics:
      - numerics.md
      - The adaptive time step: adaptive.md
  - Sweeps and clusters: sweeps.md
  - Reproducing the paper: reproducing.md
  - Coarsening: coarsening.md
  - Periodic cells and shear: periodic.md
  - Your own Evolver model: models.md
  - The engine:
      - How the pieces fit: engine.md
      - Effects: reference/effects.md
  - Validation:
      - validation/index.md
      - Accuracy and cost of the numerics: benchmarks.md
      - The wet lens as its borders vanish: wet_to_dry.md
      - T1s and random foams: t1.md
      - Flow past an obstacle: obstacle.md
      - Stability and faults: stability.md
  - API reference: api.md
