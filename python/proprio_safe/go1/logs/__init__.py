"""Go1 logs: the binary log file (:mod:`.log`), its record layouts (:mod:`.records`), the result
of a run (:mod:`.run_result`) and the offline replay of a runner log through the estimation
(:mod:`.replay`)."""
