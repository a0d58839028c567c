# Two entry points: `make demo` and `make test`. Both create .venv if missing,
# install the system libraries the stack needs, install the project, then run.
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
SGPG := $(VENV)/bin/sgpg
DEMO_OUT ?= runs/demo
# System libraries: open3d needs libusb-1.0; pybullet's EGL renderer needs Mesa's EGL/GL.
SYS_LIBS := libusb-1.0.so.0 libEGL.so.1 libGL.so.1
SYS_PKGS := libusb-1.0-0 libegl1 libgl1 libgl1-mesa-dri libgomp1

.PHONY: demo test test-fast bench setup sysdeps clean

demo: setup
	$(SGPG) demo --out $(DEMO_OUT)

# Two tiers: the fast one (unit and integration tests, well under 3 minutes) first, then the heavy
# one (SfM, pybullet flights, rendering, client servers, the end-to-end smoke run).
# Both run on two pytest-xdist workers; the heavy one test by test except the tests of one shared SfM model,
# which stay on one worker (--dist loadgroup, tests/test_eval.py), so that it is built once.
test: setup
	@set -e; for tier in "not slow and not bench|-n 2" "slow and not bench|-n 2 --dist loadgroup"; do \
	  sel=$${tier%%|*}; par=$${tier#*|}; echo "== pytest -m '$$sel' $$par"; \
	  set +e; $(PY) -m pytest -q -m "$$sel" $$par; rc=$$?; set -e; \
	  if [ $$rc -eq 5 ]; then echo "no tests in this tier"; rc=0; fi; [ $$rc -eq 0 ] || exit $$rc; \
	done

test-fast: setup
	$(PY) -m pytest -q -m "not slow and not bench" -n 2

# The self-contained benchmarks: micro-benchmarks of single steps (bench/micro), then end-to-end experiments
# (bench/experiments; real_site wants your site file, speed --old an older checkout: run those by hand). The
# flights of energy and sensitivity take most of it. Each is `python -m bench.micro.NAME` or
# `python -m bench.experiments.NAME`; summary.py rewrites bench/README.md's table and docs/RESULTS.md.
MICRO := geometry heuristic route planner scaling sim missions speed_steps
EXPERIMENTS := economy recon energy speed sensitivity global_views share share_floor
bench: setup
	@set -e; for s in $(MICRO); do echo "== bench.micro.$$s"; $(PY) -m bench.micro.$$s; done; \
	for s in $(EXPERIMENTS); do echo "== bench.experiments.$$s"; $(PY) -m bench.experiments.$$s; done; \
	$(PY) -m bench.summary; $(PY) -m bench.results_page

setup: sysdeps $(VENV)/.installed

sysdeps:
	@missing=""; for l in $(SYS_LIBS); do ldconfig -p | grep -q "$$l" || missing="$$missing $$l"; done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
	    echo "installing system packages for:$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(SYS_PKGS) >/dev/null; \
	  else \
	    echo "missing system libraries:$$missing"; \
	    echo "run: sudo apt-get install -y $(SYS_PKGS)"; exit 1; \
	  fi; \
	fi

$(VENV)/.installed: pyproject.toml
	@test -x $(PY) || python3 -m venv $(VENV)
	@# uv installs the same versions as pip in a tenth of the time (33 s against 5 min here, cold caches); pip if uv fails
	$(PY) -m pip install -q uv && $(VENV)/bin/uv pip install -q --native-tls --python $(PY) -e '.[test,cluster]' || \
	  { $(PY) -m pip install -q --upgrade pip && $(PY) -m pip install -q -e '.[test,cluster]'; }
	@touch $@

clean:
	rm -rf $(VENV) runs build *.egg-info
