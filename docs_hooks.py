"""mkdocs hook (mkdocs.yml ``hooks:``): the docstrings' Sphinx roles (``:class:`~a.b.C```,
``:func:``, ``:meth:``, ...) as mkdocstrings cross-references: a link where the target is in the
API reference, else the name in code (``optional``: an unresolved one is no warning)."""

from __future__ import annotations

import re

ROLE = re.compile(r":(?:class|func|meth|mod|data|attr|exc|obj):<code>(~?)([\w.]+)(\(\))?</code>")


def _ref(m: re.Match) -> str:
    short, target, call = m.group(1), m.group(2), m.group(3) or ""
    shown = target.rsplit(".", 1)[-1] if short else target
    if "." not in target:
        return f"<code>{shown}{call}</code>"
    return (f'<autoref optional identifier="{target}"><code>{shown}{call}</code>'
            "</autoref>")


def on_page_content(html: str, **kwargs) -> str:
    return ROLE.sub(_ref, html)
