# Set-up is idempotent: LIGGGHTS only when missing (and only as root), the venv only when absent.
PYTHON ?= python3
VENV := .venv

.PHONY: demo test setup liggghts api-docs

demo: setup
	$(VENV)/bin/contactnet run cases/smoke/cylinder_in_volume.toml -o runs/demo --force

test: setup
	$(VENV)/bin/python -m pytest -q

# the API reference (docstrings of contactnet.api) as HTML in build/api (tests/test_api_docs.py builds it too)
api-docs: setup
	$(VENV)/bin/python -m pdoc contactnet.api -o build/api

setup: liggghts $(VENV)/.installed

# reinstall only when the package metadata changes (the install is editable: code changes need none)
$(VENV)/.installed: pyproject.toml | $(VENV)/bin/python
	$(VENV)/bin/pip install -q -e '.[test]'
	touch $@

liggghts:
	@if ! command -v liggghts >/dev/null 2>&1; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing LIGGGHTS (apt-get, about 1.5 min)"; \
	    DEBIAN_FRONTEND=noninteractive apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq liggghts >/dev/null; \
	  else \
	    echo "LIGGGHTS is not installed: run  sudo apt-get install -y liggghts  (tests that need it will be skipped)"; \
	  fi; \
	fi

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)
