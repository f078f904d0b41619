# Two entry points for a fresh machine: `make demo` and `make test` (each sets everything up first).
VENV := .venv
export MUJOCO_GL ?= egl
export HF_HUB_OFFLINE := 1

.PHONY: setup demo test bench clean

$(VENV)/.installed: pyproject.toml scripts/setup.sh
	bash scripts/setup.sh
	touch $@

setup: $(VENV)/.installed

demo: setup
	$(VENV)/bin/kiterunner demo

test: setup
	$(VENV)/bin/python -m pytest -n 2

bench: setup
	for b in world global_planner local_planner language vlp; do $(VENV)/bin/python benchmarks/$$b.py || exit 1; done

clean:
	rm -rf runs .pytest_cache
