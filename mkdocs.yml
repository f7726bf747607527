site_name: prsr
site_description: >-
  Which carton box should a robot unload first? Probabilistic support relations and
  minimum-expected-cost decisions under incomplete detection.
docs_dir: docs
theme:
  name: readthedocs
  navigation_depth: 3

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - Simulation: simulation.md
  - Learning support relations: learning.md
  - The sampler: sampler.md
  - Unloading whole containers: unloading.md
  - Decisions that beat highest first: decisions.md
  - Command line: cli.md
  - JSON schemas: schema.md
  - Architecture: architecture.md
  - Reproduction: reproduction.md
  - Benchmarks: benchmarks.md
  - API reference: api.md

# Strict builds (`mkdocs build --strict`, run by the test suite) fail on any of these.
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

hooks:
  - docs/_hooks.py

exclude_docs: |
  _hooks.py

markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - tables
  - attr_list
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true

extra_javascript:
  - javascripts/mathjax-config.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            docstring_section_style: table
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: true
