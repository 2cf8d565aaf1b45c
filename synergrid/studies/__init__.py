"""Case studies: each a function returning figures and tables (``toy``: chapter-3 examples;
``demo``: the two-area comparison behind ``make demo``; ``chapter3``: the chapter-3 studies of
``synergrid reproduce``; ``reproduce``: the inventory, the study protocol and the report)."""
