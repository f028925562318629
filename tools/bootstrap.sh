# Sourced by ./rtref and ./run_tests: makes sure .venv holds rtref and what it needs.
# Usage: . tools/bootstrap.sh EXTRA   (EXTRA: "" for the renderer, "test" for the tests)
# A stamp per extra records the pyproject.toml it was installed from, so an edit to the
# dependencies reinstalls on the next run and an unchanged checkout starts at once.
set -e
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
extra="${1:-}"
stamp="$venv/.rtref-installed${extra:+-$extra}"
python="${RTREF_PYTHON:-python3}"
if [ ! -x "$venv/bin/python" ]; then
    echo "rtref: first use: creating $venv" >&2
    "$python" -m venv "$venv"
fi
if [ ! -f "$stamp" ] || ! cmp -s "$root/pyproject.toml" "$stamp"; then
    echo "rtref: installing rtref${extra:+[$extra]} and its dependencies into $venv" >&2
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
        -e "$root${extra:+[$extra]}" >&2
    cp "$root/pyproject.toml" "$stamp"
fi
