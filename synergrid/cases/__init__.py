"""The built-in cases: the dissertation's test systems as PST data files.

The files are ``synergrid/cases/data/*.m`` (readable by PST itself), their comments say
where every block of numbers comes from, and ``docs/cases.md`` describes them.  The
functions are those of :mod:`synergrid.case.builtin`.

>>> from synergrid import cases
>>> cases.names()
['smib', 'smib_svc', 'wscc9', 'kundur', 'kundur_svc', 'ieee50']
>>> case = cases.load("wscc9")
"""

from synergrid.case.builtin import info, load, names, path

__all__ = ["names", "load", "info", "path"]
