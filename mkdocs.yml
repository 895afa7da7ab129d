site_name: foliation
site_description: Manipulation planning on constraint graphs, with pinocchio and coal
strict: true

# broken links and anchors fail the strict build
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
    - toc.follow

hooks:
  - docs/hooks/problem_reference.py

exclude_docs: |
  hooks/

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true

# display maths of the docstrings (see docs/hooks/griffe_roles.py)
extra_css:
  - stylesheets/extra.css

extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - docs/hooks/griffe_roles.py:ReSTRoles
            docstring_style: google
            docstring_options:
              ignore_init_summary: true
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2

nav:
  - Home: index.md
  - Concepts: concepts.md
  - Tutorials:
      - tutorials/index.md
      - "Bi-RRT by hand": tutorials/birrt-by-hand.md
      - "Constraint graph by hand": tutorials/graph-by-hand.md
      - "The practical: grasp-ball": tutorials/grasp-ball.md
      - "The box variant": tutorials/grasp-ball-in-box.md
  - Problem files: reference/problem-files.md
  - API reference:
      - api/index.md
      - foliation: api/foliation.md
      - model: api/model.md
      - configuration: api/configuration.md
      - collision: api/collision.md
      - constraints: api/constraints.md
      - solver: api/solver.md
      - paths: api/paths.md
      - validation: api/validation.md
      - planners: api/planners.md
      - manipulation: api/manipulation.md
      - optimization: api/optimization.md
      - problems: api/problems.md
      - goals: api/goals.md
      - campaign: api/campaign.md
