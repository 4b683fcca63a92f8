# The two commands a newcomer runs: `make demo` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test bench install constraints clean

# constraints.txt pins every version installed here (pyproject.toml keeps ranges for users)
$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -c constraints.txt --upgrade pip
	$(PY) -m pip install -q -c constraints.txt -e '.[test]'
	$(PY) -m contactmip.app.precompile  # compile and cache bnb's numba kernels once, ahead of any solve
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(PY) -m contactmip demo --out out

test: $(STAMP)
	$(PY) -m pytest -q

constraints: $(STAMP)
	{ head -n 2 constraints.txt; $(PY) -m pip freeze --all --exclude-editable; } > constraints.txt.new
	mv constraints.txt.new constraints.txt

clean:
	rm -rf $(VENV) out build *.egg-info
