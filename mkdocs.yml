# The documentation site: the guides in docs/ and the API reference generated from the docstrings
# (mkdocstrings, static analysis with griffe: nothing is imported).  tests/test_docs.py builds it
# with --strict, so a broken reference or link fails the suite.
site_name: reactive_lang
site_description: A declarative robot-programming language and its robust reactive controller.
docs_dir: docs
strict: true
theme:
  name: mkdocs
nav:
  - Home: index.md
  - Python API tutorial: python.md
  - API reference: reference.md
  - Language: language.md
  - Editors: editors.md
  - Your own robot: robots.md
  - The run in the browser: view.md
  - Architecture: architecture.md
  - Contracts: contracts.md
  - Compliance: compliance.md
  - Robust bounds: robust-bounds.md
  - Reliability: reliability.md
  - Performance: performance.md
  - Paper reproduction: paper-reproduction.md
  - Design decisions: decisions.md
markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: info   # robust-bounds.md has math like [a](b + c), not links
plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
