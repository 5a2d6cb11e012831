# Sourced by scripts/main.sh and scripts/test.sh: create (once) and activate the project venv,
# then install the package with the extras given in $1 (e.g. "[test]").
VENV="${BBMPC_VENV:-.venv}"
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
# shellcheck disable=SC1091
. "$VENV/bin/activate"
python -m pip install -q --upgrade pip
python -m pip install -q ".$1"
