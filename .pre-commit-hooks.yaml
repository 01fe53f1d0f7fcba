# pre-commit hooks for repositories of PSL rule files (https://pre-commit.com).
# In the repository's .pre-commit-config.yaml:
#   - repo: <this repository>
#     rev: <a tag>
#     hooks:
#       - id: pslc-lint
#       - id: pslc-fmt
- id: pslc-lint
  name: pslc lint
  description: "Report syntax errors, resolution errors and lints in PSL rule files"
  entry: pslc lint --format concise
  language: python
  files: \.psl$
  types: [file]
  require_serial: false
- id: pslc-fmt
  name: pslc fmt --check
  description: "Fail when a PSL rule file is not in pslc's canonical form (run `pslc fmt` to fix)"
  entry: pslc fmt --check
  language: python
  files: \.psl$
  types: [file]
