# Every target first runs the idempotent set-up (seconds when already done).
PY := .venv/bin/python

.PHONY: setup main online test study studies bench bench-ucav bench-online node-range race
setup:
	@bash scripts/setup.sh

# the main job: offline case 1 with hp refinement, result file and figures
main: setup
	$(PY) -m pyomo_ucav.cli plan models/scenarios/offline_case1.toml --out runs/offline_case1

# online case 1 (rolling horizon; plans offline case 1 first when runs/offline_case1 is missing or stale)
online: setup
	$(PY) -m pyomo_ucav.cli online models/scenarios/online_case1.toml --out runs/online_case1

# the default (fast) test run; CI runs exactly this
test: setup
	$(PY) -m pytest -q

# long studies: node-range tables, full cases (marked @pytest.mark.slow)
study: setup
	$(PY) -m pytest -q -m slow

bench: setup
	$(PY) bench/bench_engine.py
	$(PY) bench/bench_hp.py

# UCAV planning: offline cases end to end (split by stage), growth with size, IPOPT settings (long)
bench-ucav: setup
	$(PY) bench/bench_ucav.py plan --reps 3
	$(PY) bench/bench_ucav.py scaling
	$(PY) bench/bench_ipopt.py --reps 2

# online windows: wall time per window, split by stage, determinism (3 runs per case)
bench-online: setup
	$(PY) bench/bench_online.py --reps 3

# the race against the peers, in their own environments (bench/peers/; long: dymos fails slowly)
race: setup
	$(PY) bench/race.py --rounds 5

# paper Tables 5 and 6, Figs 15 and 16 (long: runs/node_range/)
node-range: setup
	$(PY) examples/node_range_study.py

# studies on Dask (long; pyomo-ucav sweep): 200 random pop-up threats on online case 1 (after
# `make main`, whose offline plan every run reuses), and Tables 5 and 6 in parallel
studies: main
	$(PY) -m pyomo_ucav.cli sweep examples/studies/popup_threats.toml --out runs/popup_threats
	$(PY) -m pyomo_ucav.cli sweep examples/studies/node_ranges_case1.toml --out runs/node_ranges_case1
	$(PY) -m pyomo_ucav.cli sweep examples/studies/node_ranges_case2.toml --out runs/node_ranges_case2
