# The two set-up commands (README):
#   make lab    set everything up, then open JupyterLab on the quickstart notebook
#   make test   set everything up, then run every test (engine, rig, widget in a real browser, notebooks)
VENV    ?= .venv
PY      := $(VENV)/bin/python
PYTHON  ?= python3
ROOT_FLAG := $(if $(filter 0,$(shell id -u)),--allow-root,)

.PHONY: lab test setup warm app browser node-tools lint bench demo clean

# The environment: one venv with the project (editable) and its lab and test extras.
$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[lab,test]"
	touch $@

setup: $(VENV)/.installed

# Compile the numba kernels into their cache now, so the first brush stroke does not wait ~4 s.
warm: setup
	$(PY) -m falloff.engine.warmup

# Chromium for the browser tests. Here (Debian, root) it is the distribution's package; elsewhere
# Playwright's own download is the ordinary route. FALLOFF_CHROMIUM overrides the path.
browser:
	@if [ -n "$$FALLOFF_CHROMIUM" ] || command -v chromium >/dev/null 2>&1; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	else $(VENV)/bin/playwright install chromium; fi

# The Khronos glTF validator (npm) that the export tests run under Node.js.
node-tools:
	@[ -d tests/.node/node_modules/gltf-validator ] || sh tests/setup_gltf_validator.sh

lab: setup warm
	$(VENV)/bin/jupyter lab $(ROOT_FLAG) --ServerApp.root_dir="$(CURDIR)" --LabApp.default_url=/lab/tree/notebooks/01-quickstart.ipynb

demo: setup
	$(PY) -m falloff.engine.demo

# The editor as a web page for a class (Voila): make app MESH=path/to/mesh.obj
app: setup warm
	$(VENV)/bin/falloff app $(MESH)

test: setup browser node-tools warm
	$(VENV)/bin/ruff check .
	$(PY) -m pytest

bench: setup
	$(PY) bench/run.py

clean:
	rm -rf $(VENV) build dist *.egg-info test-artifacts tests/.node
