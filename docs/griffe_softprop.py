"""A griffe extension for the API reference (mkdocs.yml: mkdocstrings' ``extensions``): softprop's docstrings
are numpy-style with reStructuredText touches, rendered by mkdocstrings as Markdown. Two rewrites make them read
as intended:

* a run of doctest lines (``>>> ...``, ``... ...`` and their output, up to a blank line) becomes a ``pycon``
  code block (as Markdown, ``>>>`` would be nested block quotes and ``r["a"]["b"]`` a reference link);
* (``# doctest: +SKIP`` flags are dropped from them);
* a reST role, ``:func:`name``` or ``:meth:`text <target>```, becomes the code span ``name`` (``text``).
"""
from __future__ import annotations

import re

import griffe

_ROLE = re.compile(r":(?:py:)?(?:func|meth|class|mod|data|attr|obj|exc|const|ref|term|doc):`(?P<body>[^`]+)`")
_FENCE = re.compile(r"^\s*(```|~~~)")
_FLAGS = re.compile(r"\s*# doctest: [+-]\w+(, *[+-]\w+)*\s*$")


def _role(m: re.Match) -> str:
    body = m["body"].strip()
    text = body.split("<", 1)[0].strip() if "<" in body and body.endswith(">") else body
    return f"`{text.lstrip('~')}`"


def rewrite(text: str) -> str:
    """The docstring ``text`` with doctest runs fenced and reST roles turned into code spans."""
    out: list[str] = []
    in_fence = in_doctest = False
    out_indent = ""
    for line in text.splitlines():
        stripped = line.lstrip()
        if _FENCE.match(line) and not in_doctest:
            in_fence = not in_fence
            out.append(line)
            continue
        if in_fence:
            out.append(line)
            continue
        if in_doctest and not stripped:
            out.append(out_indent + "```")
            in_doctest = False
        elif not in_doctest and stripped.startswith(">>>"):
            out_indent = line[: len(line) - len(stripped)]
            out.append(out_indent + "```pycon")
            in_doctest = True
        out.append(_FLAGS.sub("", line) if in_doctest else _ROLE.sub(_role, line))
    if in_doctest:
        out.append(out_indent + "```")
    return "\n".join(out)


class SoftpropDocstrings(griffe.Extension):
    """Rewrite every docstring of the loaded package once (see the module docstring)."""

    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None and obj.docstring.value:
            obj.docstring.value = rewrite(obj.docstring.value)
