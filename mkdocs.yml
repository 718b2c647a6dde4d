site_name: Suspension Studio
site_description: Active-suspension design for heavy trucks, a quarter-car and a 7-DOF half-car with a bogie rear axle
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - media: "(prefers-color-scheme: light)"
      scheme: default
      toggle:
        icon: material/brightness-7
        name: Dark theme
    - media: "(prefers-color-scheme: dark)"
      scheme: slate
      toggle:
        icon: material/brightness-4
        name: Light theme

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            members_order: source
            show_root_heading: true

nav:
  - Home: index.md
  - User guide:
      - The dashboard: guide/index.md
      - Design and compare: guide/design.md
      - GA-LQR: guide/ga.md
      - Pareto design (NSGA-II): guide/pareto.md
      - Analysis: guide/analysis.md
      - Output feedback and discrete time: guide/output-feedback.md
      - Saved designs and exports: guide/designs.md
  - Model and assumptions: model-assumptions.md
  - What is reproduced: reproduction.md
  - Service API: api.md
  - Deploying: deploying.md
  - Performance: performance.md
  - Contributing: contributing.md
  - API reference:
      - reference/index.md
      - core.base: reference/base.md
      - core.numerics: reference/numerics.md
      - core.models: reference/models.md
      - core.simulation: reference/simulation.md
      - core.design: reference/design.md
      - core.output_feedback: reference/output_feedback.md
      - core.optimisation: reference/optimisation.md
      - core.studies: reference/studies.md
      - core.exports: reference/exports.md
      - core.engine: reference/engine.md
      - core.warmup: reference/warmup.md
