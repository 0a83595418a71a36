site_name: robcal
site_description: Kinematic calibration of serial industrial robots from distances, positions and contacts
repo_url: https://github.com/robcal/robcal
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - toc.follow
    - search.highlight
    - content.code.copy
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            members_order: source
            heading_level: 2
            show_root_heading: true
            show_root_full_path: true
            show_signature: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            merge_init_into_class: true
            filters: ["!^_"]
            # the docstrings' Sphinx roles (:func:`x`) as links (a path from the repository root)
            extensions:
              - tools/griffe_roles.py:SphinxRoles
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - attr_list
  - pymdownx.highlight
  - pymdownx.inlinehilite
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
      - API reference:
          - Overview: api/index.md
          - Robot, kinematics, parameters: api/robot.md
          - Measurement models: api/measurements.md
          - Files (io): api/io.md
          - Instruments: api/instruments.md
          - Problems: api/problems.md
          - Estimators: api/estimators.md
          - Identifiability and assessment: api/analysis.md
          - Calibration, campaigns, fleets: api/calibration.md
          - Pipeline stages: api/pipeline.md
          - Planning: api/planning.md
          - Compensation: api/compensation.md
          - Simulation and studies: api/simulation.md
          - Reports: api/report.md
          - Errors, sizes, outputs, testing: api/errors.md
  - Benchmarks: benchmarks.md
  - Development:
      - Developing robcal: development.md
      - Design: DESIGN.md
      - Mutation testing: mutation.md
  - Changelog: changelog.md
