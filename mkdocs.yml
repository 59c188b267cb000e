site_name: pvfc
site_description: Passive Velocity Field Control (Li & Horowitz, IEEE T-RA 1999) for any robot, on Pinocchio
repo_name: pvfc
strict: true
exclude_docs: |
  make_gallery.py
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
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - Architecture: architecture.md
  - User guide:
      - Your own robot: robots.md
      - Velocity fields: fields.md
      - Fields taught by demonstration: demonstrations.md
      - Task space: task-space.md
      - Curves that cross themselves: suspended.md
      - The fixed-rate loop on hardware: fixed-rate.md
      - Hardware effects, simulated: hardware.md
      - From simulation to a robot: realtime.md
      - The viewer: viewer.md
      - Scenarios and the CLI: scenarios.md
      - The energy report: energy-report.md
      - Sweeps on Dask: sweeps.md
      - Speed, and many runs at once: speed.md
  - Gallery: gallery.md
  - API reference:
      - pvfc: api/pvfc.md
      - Model: api/model.md
      - Fields: api/fields.md
      - Control: api/control.md
      - Simulation: api/simulation.md
      - Viewer and plots: api/viz.md
      - Experiments: api/experiments.md
      - Sweeps: api/sweep.md
