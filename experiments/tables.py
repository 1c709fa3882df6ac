"""Every table the experiments write: the one list for code that looks a table's row up."""

from experiments.table1 import TABLE1
from experiments.table2 import TABLE2

TABLES = (TABLE1, TABLE2)
