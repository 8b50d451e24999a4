# The two quick-start targets each create .venv and install the package on first use.
PY ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
OUT ?= out

.PHONY: reproduce test test-slow lint lock clean system-deps

# Debian's graphviz (diagram SVG) and chromium (browser tests of report.html): installed when
# missing and running as root (CI is); otherwise a warning and the dependent steps skip.
system-deps:
	@command -v dot >/dev/null && command -v chromium >/dev/null || \
	 { [ "$$(id -u)" = 0 ] && apt-get update -q && \
	   DEBIAN_FRONTEND=noninteractive apt-get install -y -q graphviz chromium >/dev/null; } || \
	 echo "warning: install graphviz and chromium: sudo apt-get install -y graphviz chromium"

# Installs the versions pinned in constraints.txt (`make lock` refreshes them).
$(STAMP): pyproject.toml constraints.txt
	$(PY) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -c constraints.txt -e '.[test]'
	touch $(STAMP)

reproduce: $(STAMP) system-deps
	MPLBACKEND=Agg $(VENV)/bin/biped-zmp reproduce --out $(OUT)

test: $(STAMP) system-deps
	MPLBACKEND=Agg $(VENV)/bin/python -m pytest -q

test-slow: $(STAMP) system-deps
	MPLBACKEND=Agg $(VENV)/bin/python -m pytest -q -m slow

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

# Re-resolve the newest versions pyproject allows and pin them in constraints.txt.
lock:
	rm -rf .lock-venv && $(PY) -m venv .lock-venv
	.lock-venv/bin/pip install -q --upgrade pip
	.lock-venv/bin/pip install -q -e '.[test]'
	{ echo "# Exact versions for reproducible numbers; refresh with \`make lock\`."; \
	  .lock-venv/bin/pip freeze --exclude-editable | grep -v '^biped'; } > constraints.txt
	rm -rf .lock-venv

clean:
	rm -rf $(VENV) $(OUT)
