"""Rule params as the HTML report shows them: Snakemake's ``--report`` prints every param of a
job as ``name=value`` (``format(value)``), so a caption in reStructuredText or a whole scene
would be shown raw. :func:`shown` wraps a param so that ``format`` gives a short text while
everything else sees the value itself: ``repr`` (what Snakemake compares to decide a rerun, so
wrapping a param reruns nothing), ``str`` (what the report's caption templates render),
equality, ``json.dumps`` and the job's script (the wrapper pickles with its value)."""

from __future__ import annotations


class _ShownStr(str):
    """A string whose ``format`` is a short text (:func:`shown`)."""

    def __new__(cls, value: str, text: str):
        obj = super().__new__(cls, value)
        obj.text = text
        return obj

    def __format__(self, spec: str) -> str:
        return format(self.text, spec)

    def __reduce__(self):
        return (_ShownStr, (str(self), self.text))


class _ShownDict(dict):
    """A mapping whose ``format`` is a short text (:func:`shown`)."""

    def __init__(self, value, text: str):
        super().__init__(value)
        self.text = text

    def __format__(self, spec: str) -> str:
        return format(self.text, spec)

    def __reduce__(self):
        return (_ShownDict, (dict(self), self.text))


def shown(value, text: str):
    """``value`` (a string or a mapping) shown as ``text`` in Snakemake's HTML report; the same
    value for everything else (see the module docstring)."""
    if isinstance(value, str):
        return _ShownStr(value, text)
    if isinstance(value, dict):
        return _ShownDict(value, text)
    raise TypeError(f"shown: a string or a mapping, not {type(value).__name__}")


def brief(mapping, limit: int = 100) -> str:
    """``k=v, ...`` of a mapping's leaves (nested keys joined by ``.``) when that fits in
    ``limit`` characters, else the number of settings and the first keys."""
    leaves = []

    def walk(m, prefix):
        for k, v in dict(m).items():
            if isinstance(v, dict):
                walk(v, f"{prefix}{k}.")
            else:
                leaves.append((f"{prefix}{k}", v))

    walk(mapping, "")
    text = ", ".join(f"{k}={v}" for k, v in leaves)
    if len(text) <= limit:
        return text
    keys = ", ".join(k for k, _ in leaves[:4])
    return f"{len(leaves)} settings ({keys}, ...)"
