# The two commands a newcomer runs: `make demo` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test bench install browser constraints clean

# constraints.txt pins every version installed here (pyproject.toml keeps ranges for users)
$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -c constraints.txt --upgrade pip
	$(PY) -m pip install -q -c constraints.txt -e '.[test]'
	$(PY) -m contactmip.app.precompile  # compile and cache bnb's numba kernels once, ahead of any solve
	touch $(STAMP)

install: $(STAMP)

# tests/test_html_views.py opens the --html pages in Debian's chromium: install it where apt-get can
browser:
	@test -x /usr/bin/chromium || ! command -v apt-get >/dev/null || \
		{ apt-get update -q && apt-get install -y -q chromium; } || \
		echo "make: could not install chromium; tests/test_html_views.py will be skipped"

demo: $(STAMP)
	$(PY) -m contactmip demo --out out

test: $(STAMP) browser
	$(PY) -m pytest -q

constraints: $(STAMP)
	{ head -n 2 constraints.txt; $(PY) -m pip freeze --all --exclude-editable; } > constraints.txt.new
	mv constraints.txt.new constraints.txt

clean:
	rm -rf $(VENV) out build *.egg-info
