site_name: pcnav
site_description: Place-cell actor-critic with path-matrix replay for a differential-drive robot in PyBullet
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
hooks:
  - tools/mkdocs_hooks.py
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
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            docstring_style: sphinx
            show_root_heading: true
            heading_level: 3
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - How-to guides:
      - Your own world: howto/worlds.md
      - Sweeps, resume and clusters: howto/sweeps.md
      - Export to CSV and pandas: howto/export.md
      - Gymnasium and MaskablePPO: howto/gym.md
      - The noise sweep: howto/noise-sweep.md
      - Animations: howto/animations.md
      - A new replay strategy or study: howto/extend.md
  - Reference:
      - Configuration keys: reference/config.md
      - Config files: reference/config-files.md
      - Command line: reference/cli.md
      - Python API: reference/api.md
      - File formats: reference/formats.md
      - Guarantees and tests: reference/guarantees.md
  - Explanation:
      - The model: model.md
      - Modelling choices: choices.md
      - How pcnav is built: explanation/architecture.md
      - The robot: explanation/robot.md
      - The learning core: explanation/learning-core.md
  - Studies:
      - Table I, reproduced: studies/table1.md
      - Worlds of any size and shape: studies/structured-worlds.md
      - Stuck robots and familiarity: studies/stuck.md
      - Replay strategies and the budget: studies/budget-curve.md
      - Odometry noise: studies/odometry-noise.md
      - Replay against deep RL: studies/compare-rl.md
      - "Worlds that change: detours and shortcuts": studies/change.md
      - The body robot: studies/body-robot.md
      - Localization under wheel slip: localization.md
  - Benchmarks: benchmarks.md
  - Changelog: changelog.md
