site_name: skidsteer
site_description: A pymunk sandbox for trajectory-tracking controllers on skid-steering robots
repo_name: skidsteer
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
      primary: teal

hooks:
  - docs/hooks/readme.py

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format
  - pymdownx.arithmatex:
      generic: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            extensions:
              - griffe_pydantic:
                  schema: false

not_in_nav: |
  reproduction/*/comparison.md

nav:
  - Home: index.md
  - Level files: levels.md
  - Level runs in CI: ci.md
  - Architecture: architecture.md
  - The physics: physics.md
  - The paper: paper.md
  - The camera and the pose filter: vision.md
  - Reproduction: reproduction.md
  - Leaderboard: leaderboard.md
  - Contributing: contributing.md
  - Changelog: changelog.md
  - API reference:
      - World (levels, robot, trajectories, types): api/world.md
      - Controllers: api/controllers.md
      - Backends: api/backends.md
      - Sensing: api/sensing.md
      - Simulation and runs: api/sim.md
      - Tools (identify, batch, sweep): api/tools.md
      - Testing (pytest plugin, baselines): api/testing.md
      - Gymnasium environment: api/gym.md
