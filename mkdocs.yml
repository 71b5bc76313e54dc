site_name: fwguide
site_description: Guidance (outer-loop) laws for fixed-wing UAVs — path following, geolocation, target tracking
docs_dir: docs
site_dir: site
strict: true
nav:
  - Home: index.md
  - Paths and frames: paths.md
  - Missions: missions.md
  - Guidance laws:
      - Sliding mode: laws/sliding-mode.md
      - Geometric: laws/geometric.md
      - Vector field: laws/vector-field.md
      - LQR: laws/lqr.md
      - ArduPilot L1: laws/l1.md
      - PX4 NPFG: laws/npfg.md
  - The Dubins limit: limit.md
  - Tracking: tracking.md
  - Geolocation: geolocation.md
  - PX4 flight logs: flight-logs.md
  - JSBSim: jsbsim.md
  - Sweeps: sweeps.md
  - API reference: api.md
not_in_nav: |
  results/**
validation:
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            show_source: false
            docstring_style: google
            show_root_heading: true
            members_order: source
