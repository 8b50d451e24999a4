# The two quick-start targets each create .venv and install the package on first use.
PY ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
OUT ?= out

.PHONY: reproduce test test-slow clean system-deps

# Debian's graphviz (diagram SVG) and chromium (browser tests of report.html): installed when
# missing and running as root (CI is); otherwise a warning and the dependent steps skip.
system-deps:
	@command -v dot >/dev/null && command -v chromium >/dev/null || \
	 { [ "$$(id -u)" = 0 ] && apt-get update -q && \
	   DEBIAN_FRONTEND=noninteractive apt-get install -y -q graphviz chromium >/dev/null; } || \
	 echo "warning: install graphviz and chromium: sudo apt-get install -y graphviz chromium"

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -e '.[test]'
	touch $(STAMP)

reproduce: $(STAMP) system-deps
	MPLBACKEND=Agg $(VENV)/bin/biped-zmp reproduce --out $(OUT)

test: $(STAMP) system-deps
	MPLBACKEND=Agg $(VENV)/bin/python -m pytest -q

test-slow: $(STAMP) system-deps
	MPLBACKEND=Agg $(VENV)/bin/python -m pytest -q -m slow

clean:
	rm -rf $(VENV) $(OUT)
