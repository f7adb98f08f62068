# The ctc site: `make docs` builds it offline into site/ (strict: a broken link or reference fails the build).
site_name: ctc — computed-torque control on Pinocchio
site_description: Computed-torque control of robot manipulators for any fixed-base URDF
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false  # the built site opens from the file system, no server needed
theme:
  name: material
  features: [navigation.sections, navigation.top, content.code.copy]
  palette: {scheme: default, primary: indigo}
plugins:
  - search
  - offline
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
hooks:
  - scripts/docs_hooks.py
markdown_extensions:
  - admonition
  - tables
  - toc: {permalink: true}
  - pymdownx.superfences
  - pymdownx.highlight
exclude_docs: |
  *.toml
validation:
  links: {absolute_links: warn, unrecognized_links: warn, anchors: warn}
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Guides:
      - The paper's study: guides/paper.md
      - Your own robot: guides/own-robot.md
      - Trajectories: guides/trajectories.md
      - Task space: guides/task-space.md
      - The plant and sensors: guides/plant.md
      - Gains and the sampled loop: guides/analysis.md
      - The library (Python): guides/library.md
      - Sweeps: guides/sweeps.md
      - Identification and adaptive control: guides/identification.md
      - Identification in depth: guides/identification-in-depth.md
      - Symbolic derivation: guides/derive.md
      - Export to a robot: guides/export.md
  - Reference:
      - Command line: reference/cli.md
      - Configuration: reference/config.md
      - Python API: reference/api.md
  - Performance: performance.md
  - Design: design.md
