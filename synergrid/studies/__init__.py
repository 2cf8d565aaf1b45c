"""Case studies: each a function returning figures and tables (``toy``: chapter-3 examples;
``demo``: the two-area comparison behind ``make demo``)."""
