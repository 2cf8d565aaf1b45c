"""The Case data model and the readers/writers of case files.

Case files are parsed, never executed: :func:`read_pst` tokenises the MATLAB subset
PST data files use and evaluates only plain arithmetic on numbers and matrices.
"""

from synergrid.case.model import Case, Table, empty_table, pad_table
from synergrid.case.pst import dumps_pst, parse_pst, read_pst, write_pst
from synergrid.case.tables import SCALARS, SPECS, Column, TableSpec

__all__ = ["Case", "Table", "Column", "TableSpec", "SPECS", "SCALARS", "empty_table", "pad_table",
           "read_pst", "parse_pst", "write_pst", "dumps_pst"]
