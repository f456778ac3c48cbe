site_name: slamnav
site_description: EKF-SLAM, potential-field navigation and a dynamic-programming way home
docs_dir: docs
site_dir: site
copyright: MIT licence — see LICENSE; cite the thesis (CITATION.cff)

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences
  - mkdocs-click

hooks:
  - docs/_hooks/click_defaults.py

exclude_docs: |
  _hooks/

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: true

validation:
  nav:
    omitted_files: info
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: info
    unrecognized_links: info

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Commands:
      - Overview: commands/index.md
      - scenarios: commands/scenarios.md
      - simulate: commands/simulate.md
      - slam: commands/slam.md
      - dataset: commands/dataset.md
      - convert: commands/convert.md
      - calibrate: commands/calibrate.md
      - eval: commands/eval.md
      - field: commands/field.md
      - navigate: commands/navigate.md
      - plan: commands/plan.md
      - grid: commands/grid.md
      - mission: commands/mission.md
      - reproduce: commands/reproduce.md
      - sweep: commands/sweep.md
      - view: commands/view.md
  - File formats: formats.md
  - Result folder and scores: results.md
  - Errors and bad input: errors.md
  - Your own robot (ROS bags, grids): own-robot.md
  - Smoothing back-ends (iSAM2, batch): smoothing.md
  - EKF internals: ekf-internals.md
  - Worlds, robots and sensors: models.md
  - Algorithms and the thesis: algorithms.md
  - Datasets: datasets.md
  - Real data never tuned on (MRCLAM): real-data.md
  - Hypothesis bank (unknown association): hypotheses.md
  - Examples (notebooks): examples.md
  - Results and benchmarks: benchmarks.md
  - Design notes: design.md
  - Development: development.md
  - API reference:
      - Overview: api/index.md
      - geometry and config: api/core.md
      - models and world: api/models.md
      - slam: api/slam.md
      - planning: api/planning.md
      - simulation, datasets, io, metrics: api/data.md
      - mission: api/mission.md
      - experiments, viz, report: api/experiments.md
