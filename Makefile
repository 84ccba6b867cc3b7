# The two commands that matter: `make demo` and `make test`. Both set everything up themselves.
.PHONY: setup demo test bench clean
SHELL := /bin/bash
PY := .venv/bin/python
QUICK ?= 0
PRODUCT ?=
SCENARIO ?=

setup:
	@tools/setup.sh

demo: setup
	@tools/isolated $(PY) -m cell_bringup.demo $(if $(PRODUCT),--product "$(PRODUCT)",) $(if $(filter 1,$(QUICK)),--quick,) $(if $(SCENARIO),--scenario "$(SCENARIO)",)

test: setup
	@tools/run_tests.sh $(ARGS)

bench: setup
	@for b in benchmarks/*.py; do echo "== $$b"; tools/isolated $(PY) $$b || exit 1; done

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log .venv/.build-stamp
