"""The Case data model and the readers/writers of case files.

Case files are parsed, never executed: :func:`read_pst` tokenises the MATLAB subset
PST data files use and evaluates only plain arithmetic on numbers and matrices;
:func:`read_matpower` reads MATPOWER cases with the same evaluator; :func:`validate`
checks a case and :func:`load_case` does all of it from a path or a built-in name.
"""

from synergrid.case.io import load_case
from synergrid.case.matpower import read_matpower
from synergrid.case.model import Case, Table, empty_table, pad_table
from synergrid.case.pst import dumps_pst, parse_pst, read_pst, write_pst
from synergrid.case.tables import SCALARS, SPECS, Column, TableSpec
from synergrid.case.validate import validate

__all__ = ["Case", "Table", "Column", "TableSpec", "SPECS", "SCALARS", "empty_table", "pad_table",
           "read_pst", "parse_pst", "write_pst", "dumps_pst", "read_matpower", "validate",
           "load_case"]
