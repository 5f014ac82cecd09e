site_name: panav
site_description: Privacy-aware robot navigation, the PANav method - point clouds to maps, candidate routes, a VLM's choice, the privacy metric, Nav2.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  font: false  # no web fonts: the site works offline and from file://
  features: [navigation.sections, navigation.top, content.code.copy, search.highlight]
  palette:
    primary: indigo
hooks:
  - docs/hooks.py  # generates the CLI reference, the benchmark tables and the changelog page
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            show_signature_annotations: true
            separate_signature: true
markdown_extensions:
  - admonition
  - tables
  - attr_list
  - toc:
      permalink: true
  - pymdownx.superfences
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - How-tos:
      - Your own building: howto/own-scan.md
      - The robot (Nav2): howto/nav2.md
      - Your robot's lidar map: howto/lidar-map.md
      - S3DIS and Table II: howto/s3dis.md
      - VLM servers and profiles: howto/vlm.md
      - Many episodes on Ray: howto/ray.md
      - People who move (simulation): howto/simulation.md
  - The method: method.md
  - Files and promises: files.md
  - CLI reference: cli.md
  - Python API: api.md
  - Benchmarks: benchmarks.md
  - Known limitations: limitations.md
  - Development: development.md
  - Changelog: changelog.md
exclude_docs: |
  hooks.py
