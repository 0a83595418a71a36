site_name: robcal
site_description: Kinematic calibration of serial industrial robots from distances, positions and contacts
repo_url: https://github.com/robcal/robcal
docs_dir: docs
strict: true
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
  - pymdownx.details
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - The paper's study: tutorials/paper-study.md
      - Planning a campaign: tutorials/planning.md
      - "Draw-wire: file to compensation": tutorials/draw-wire.md
      - Laser trackers, ballbars, 6D poses: tutorials/tracker.md
      - Campaign files (mixed instruments): tutorials/campaigns.md
      - Contact instruments (planes, sockets): tutorials/contact.md
      - Compliance and sensor errors: tutorials/compliance-and-sensor.md
      - Explaining a residual: tutorials/explain.md
      - Fleets with batch and dask: tutorials/batch.md
      - ROS 2 bags: tutorials/ros2-bags.md
  - Reading the report: reading-the-report.md
  - Concepts: concepts.md
  - Reference:
      - Commands, conventions, robot files: reference/cli.md
      - Python API (guide): reference/python-api.md
      - API reference: api/index.md
  - Benchmarks: benchmarks.md
  - Development:
      - Developing robcal: development.md
      - Design: DESIGN.md
      - Mutation testing: mutation.md
  - Changelog: changelog.md
