#!/usr/bin/env bash
# Build the documentation site into docs/_build/html: the guides, the API reference from the
# docstrings, the design, BENCHMARKS, and the example gallery (every example runs and draws its
# figures). Warnings are errors. Installs the docs extra first if it is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"

if ! "$PYTHON" -c "import sphinx, numpydoc, sphinx_gallery, myst_parser, pydata_sphinx_theme, safeplan._core" 2>/dev/null; then
  echo "==> installing safeplan with its docs extra (pip install -e '.[docs]')"
  "$PYTHON" -m pip install -e '.[docs]'
fi
rm -rf docs/_build docs/generated docs/auto_examples
MPLBACKEND=Agg "$PYTHON" -m sphinx -W --keep-going -b html docs docs/_build/html
echo "==> docs/_build/html/index.html"
