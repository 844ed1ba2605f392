"""Build the book as ``jupyter-book build --all -W --keep-going .`` does, with Sphinx reading
(and so executing) ``JOBS`` chapters at a time: ``python tools/build_book.py [JOBS]``.

jupyter-book 1's command line always reads serially; its ``build_sphinx`` takes the number of
parallel jobs, so this script calls it with the command line's own arguments for a book
(``--all``: a fresh environment; ``-W --keep-going``: every warning reported, then an error)
and ``jobs``. The chapters are independent notebooks, each executed in its own kernel, so on
the two-core machine two of them run side by side (``book/_ext/parallel_read.py`` declares
the two extensions that do not say so themselves safe for it). Exit status 0 when the build
had no warning, 1 otherwise.
"""

from __future__ import annotations

import sys
from pathlib import Path

from jupyter_book.sphinx import build_sphinx

ROOT = Path(__file__).resolve().parents[1]
JOBS = 2


def main() -> int:
    jobs = int(sys.argv[1]) if len(sys.argv) > 1 else JOBS
    result = build_sphinx(ROOT, ROOT / "_build" / "html", use_external_toc=True,
                          noconfig=True, path_config=str(ROOT / "_config.yml"),
                          confoverrides={"external_toc_path": (ROOT / "_toc.yml").as_posix(),
                                         "latex_individualpages": False},
                          builder="html", warningiserror=True, keep_going=True,
                          freshenv=True, jobs=jobs)
    return 0 if result == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
