"""The README's two set-up commands, and CI running exactly the README's test command."""

from conftest import ROOT


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    test_cmd = 'python -m pip install -e ".[test]" && python -m pytest'
    assert test_cmd in readme
    assert test_cmd in ci.splitlines()
    # the first command installs the exact versions of the lock (tests/test_environment.py)
    assert "pip install -r requirements.lock -e . && snakemake --cores 2" in readme
