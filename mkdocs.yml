site_name: wmr-gym
site_description: A Gymnasium benchmark for trajectory tracking with wheeled mobile robots
docs_dir: docs
site_dir: site
strict: true
nav:
  - Math: math.md
  - Architecture: architecture.md
  - The tracking environment: environment.md
  - Posture regulation: posture.md
  - Baselines: baselines.md
  - SB3 agents: agents.md
  - Harness and report: evaluation.md
  - The loop a robot runs: robot_loop.md
  - Benchmark protocol: protocol.md
  - Reproducibility: reproducibility.md
  - Bad input: inputs.md
  - Performance: performance.md
  - Development: development.md
  - API: api.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: numpy
            show_source: false
            members_order: source
            show_root_heading: true
