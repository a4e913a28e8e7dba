# sim.mk - simulator targets. `make mc`: the paper's section 5.2 Monte-Carlo experiment
# (30 runs x 3 noise strengths, every registered filter), table on stdout, CSVs and the
# Figure 3 PNG in build/mc/. MC_ARGS adds options (e.g. MC_ARGS="--scenario heavy-mag").
MC_ARGS ?=
mc: build/openmotion
	build/openmotion mc $(MC_ARGS)
