"""Author–year labels for the bibliography, so that the list and the citations agree.

Registers the pybtex formatting style ``authoryear`` (``bibtex_default_style`` in
``_config.yml``): the entries of pybtex's ``plain`` style, labelled "Rantzer 1996",
"Megretski and Rantzer 1997", "Skogestad et al. 1988"; two labels that coincide get a, b, ….
An entry without authors is labelled by its ``shorttitle`` field (else its title) and its
year if it has one. With ``bibtex_reference_style: label`` a citation shows the same label.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable, Iterator

from pybtex.plugin import register_plugin
from pybtex.style.formatting.plain import Style as PlainStyle
from pybtex.style.labels import BaseLabelStyle
from sphinx.application import Sphinx

_LATEX_BRACES = re.compile(r"[{}]")


def _last_name(person) -> str:
    parts = person.prelast_names + person.last_names
    text = " ".join(parts)
    text = text.replace("\\AA", "Å").replace('\\"o', "ö").replace("\\'e", "é")
    return _LATEX_BRACES.sub("", text)


def author_year_label(entry) -> str:
    """The label of one pybtex entry: surnames (at most two, else "et al.") and year."""
    year = entry.fields.get("year", "")
    persons = entry.persons.get("author") or entry.persons.get("editor") or []
    if persons:
        names = [_last_name(p) for p in persons]
        who = (names[0] if len(names) == 1 else
               f"{names[0]} and {names[1]}" if len(names) == 2 else f"{names[0]} et al.")
    else:
        who = _LATEX_BRACES.sub("", entry.fields.get("shorttitle") or entry.fields["title"])
    return f"{who} {year}".strip()


class AuthorYearLabelStyle(BaseLabelStyle):
    """Labels "Surname Year", "Surname and Surname Year", "Surname et al. Year"."""

    def format_labels(self, sorted_entries: Iterable) -> Iterator[str]:
        labels = [author_year_label(e) for e in sorted_entries]
        count, seen = Counter(labels), Counter()
        for label in labels:
            if count[label] == 1:
                yield label
            else:
                yield label + chr(ord("a") + seen[label])
                seen.update([label])


class AuthorYearStyle(PlainStyle):
    """pybtex's ``plain`` entries with author–year labels."""

    default_label_style = AuthorYearLabelStyle


def setup(app: Sphinx) -> dict:
    register_plugin("pybtex.style.labels", "authoryear", AuthorYearLabelStyle)
    register_plugin("pybtex.style.formatting", "authoryear", AuthorYearStyle)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
