# TrajBooster: `make demo` and `make test` do all the set-up on a fresh machine.
SHELL := /bin/bash
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
UV := $(PYTHON) -m uv
PLUGINS := $(sort $(wildcard plugins/*/pyproject.toml))
EDITABLES := -e ".[dev,ray]" $(foreach p,$(PLUGINS),-e $(dir $(p)))
export HF_HUB_OFFLINE := 1
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: install demo test lint bench clean lock

$(VENV)/.installed: pyproject.toml $(PLUGINS) constraints.txt
	@$(UV) --version >/dev/null 2>&1 || $(PYTHON) -m pip install --quiet "uv>=0.5"
	$(UV) venv --allow-existing --python $(PYTHON) $(VENV)
	$(UV) pip install --python $(PY) --compile-bytecode -c constraints.txt $(EDITABLES)
	@# bytecode for the project's own (editable) sources too: with PYTHONDONTWRITEBYTECODE set, as on these
	@# machines, every process would otherwise recompile them (seconds per CLI call, test and Ray worker)
	$(PY) -m compileall -q -j 0 trajbooster plugins benchmarks tests >/dev/null
	touch $@

install: $(VENV)/.installed

demo: install
	$(VENV)/bin/trajbooster run configs/default.yaml

test: install
	$(PY) -m pytest -q

lint: install
	$(VENV)/bin/ruff check trajbooster plugins tests benchmarks

bench: install
	@set -e; for b in benchmarks/[!_]*.py; do echo "== $$b"; $(PY) $$b; done

# Re-resolve every dependency at its newest allowed version (no constraints) and pin the result.
lock:
	@$(UV) --version >/dev/null 2>&1 || $(PYTHON) -m pip install --quiet "uv>=0.5"
	rm -rf .venv-lock && $(UV) venv --python $(PYTHON) .venv-lock
	$(UV) pip install --python .venv-lock/bin/python $(EDITABLES)
	( echo "# Versions CI and \`make install\` resolve to (checked by a fresh-clone \`make test\`). Regenerate: \`make lock\`."; \
	  $(UV) pip freeze --python .venv-lock/bin/python --exclude-editable ) > constraints.txt
	rm -rf .venv-lock

clean:
	rm -rf $(VENV) runs .pytest_cache
