# The two quick-start targets each create .venv and install the package on first use.
PY ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
OUT ?= out

.PHONY: reproduce test test-slow clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -e '.[test]'
	touch $(STAMP)

reproduce: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/biped-zmp reproduce --out $(OUT)

test: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/python -m pytest -q

test-slow: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/python -m pytest -q -m slow

clean:
	rm -rf $(VENV) $(OUT)
