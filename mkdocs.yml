# The microgait documentation site: the docs/ pages and the API reference generated from the
# docstrings (docs/api.md, mkdocstrings). Build: pip install -e ".[docs]" && mkdocs build --strict
site_name: microgait
site_description: Grasp-based dynamic locomotion of multi-limbed robots in microgravity (MuJoCo)
docs_dir: docs
site_dir: build/site  # build/ is git-ignored
strict: true
nav:
  - Python API: api.md
  - Metrics and units: metrics.md
  - Architecture: architecture.md
  - Planner: planner.md
  - Wrench analysis: wrench.md
  - Study: study.md
  - Cluster: cluster.md
  - Reinforcement learning: rl.md
  - Your own robot: robots.md
  - Disturbances: disturbances.md
  - Design-space search: search.md
  - Performance: performance.md
  - Reliability: reliability.md
  - Decisions: decisions.md
theme:
  name: mkdocs
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            show_if_no_docstring: false
