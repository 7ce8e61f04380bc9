#!/usr/bin/env bash
# Installs Foxglove's Python MCAP reader (PyPI `mcap`, pinned) in a virtual environment under
# ~/.cache/rinav/mcap-venv and prints that environment's python on its last line. Debian's
# python3-venv is installed first where the venv module is missing. Fails, saying why, where
# neither can be installed: the recording tests need an independent reader.
set -euo pipefail
venv="${HOME}/.cache/rinav/mcap-venv"
python="$venv/bin/python"
if [ -x "$python" ] && "$python" -c "import mcap" 2>/dev/null; then
    echo "$python"
    exit 0
fi
if ! /usr/bin/python3 -m venv --help >/dev/null 2>&1; then
    sudo=""
    if [ "$(id -u)" != 0 ]; then sudo="sudo -n"; fi
    { $sudo apt-get update -qq && DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq python3-venv; } >&2
fi
rm -rf "$venv"
/usr/bin/python3 -m venv "$venv" >&2
"$venv/bin/pip" install -q "mcap==1.6.0" >&2
"$python" -c "import mcap" >&2
echo "$python"
