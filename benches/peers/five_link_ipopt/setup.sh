#!/usr/bin/env bash
# One command to set up the IPOPT peer of the five-link benchmark:
#     bash benches/peers/five_link_ipopt/setup.sh
# Creates benches/peers/five_link_ipopt/.venv (python3 -m venv) and pip-installs
# requirements.txt (casadi with IPOPT+MUMPS, numpy). Not used by the Rust build or tests.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
python3 -m venv "$here/.venv"
"$here/.venv/bin/python" -m pip install --upgrade pip >/dev/null
"$here/.venv/bin/python" -m pip install -r "$here/requirements.txt"
"$here/.venv/bin/python" -c "import casadi, numpy; print('casadi', casadi.__version__, 'numpy', numpy.__version__)"
