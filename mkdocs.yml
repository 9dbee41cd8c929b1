site_name: victimfusion
site_description: Victim detection for search-and-rescue robots
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  font: false            # no web fonts: the docs build and read offline
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
extra_css:
  - stylesheets/extra.css
hooks:
  - scripts/docgen.py    # <!-- generated: cli|config|scenario --> in a page
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
validation:
  nav:
    omitted_files: info   # a page not in the nav still builds (and its links are checked)
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - Replay your robot's bag: tutorials/replay-bag.md
      - Run live on ROS 2: tutorials/live-ros2.md
      - The operator console: tutorials/console.md
      - Tune with learn: tutorials/learn.md
      - Write a scenario and evaluate: tutorials/scenario.md
      - Several robots: tutorials/multi-robot.md
  - Concepts:
      - The thesis, chapter by chapter: concepts/thesis.md
      - The pipeline: concepts/pipeline.md
      - Feature detectors (4.2): concepts/detectors.md
      - Feature tracking (4.3): concepts/tracking.md
      - Object fusion (4.4): concepts/fusion.md
      - Classification (4.5): concepts/classification.md
      - Verification (4.6): concepts/verification.md
      - Geometry, maps, ray casting: concepts/geometry.md
      - The runtime loop: concepts/runtime.md
      - Components: concepts/components.md
      - Unseen sites: concepts/unseen-sites.md
  - Guides:
      - First recording, reports and exports: guide/demo-and-reports.md
      - Operator verification: guide/verification.md
      - ROS 2: guide/ros2.md
      - Foxglove and MCAP: guide/foxglove.md
      - Message bus and nodes: guide/bus.md
      - Sensor-level simulation: guide/sensor-level.md
  - Reference:
      - Command line: reference/cli.md
      - Configuration: reference/configuration.md
      - Fusion performance: reference/fusion-performance.md
      - Messages: reference/messages.md
      - Files: reference/files.md
      - Scenario schema: reference/scenario.md
      - Topics: reference/topics.md
      - Python API: reference/api.md
      - Journal: reference/journal.md
      - Security: reference/security.md
      - Benchmarks: reference/benchmarks.md
