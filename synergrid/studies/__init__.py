"""Case studies, each module named by the system or the mechanism it studies; the chapter
of the dissertation is the registry's metadata (``synergrid reproduce --list``).

``toy``: the chapter-3 examples; ``demo``: the two-area comparison behind ``make demo``;
``smib_wscc9``: the SMIB and WSCC 9-bus studies (chapter 3); ``two_area``: the two-area
cases I and II (chapter 3); ``fifty_machine``: the 50-machine system (chapter 3);
``svc_coordination``: the synergetic controller coordinated with an SVC (chapter 4);
``rl_supervisor``: the Q-learning supervisor (chapter 5); ``smallsignal``, ``robust``,
``beyond``: the studies beyond the dissertation; ``reproduce``: the inventory, the study
protocol and the report."""
