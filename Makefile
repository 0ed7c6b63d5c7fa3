# Build and test plumbing. Needs only python3 (with its venv module) and make; every target
# that runs project code first creates .venv and installs the package with its dev extra.
# The install is redone when pyproject.toml changes (the stamp file is older than it).

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-dev
PLOT_DIR := out/plots

.DEFAULT_GOAL := help
.PHONY: help venv demo test lint bench plots clean distclean

help:
	@echo "make demo       build the FMU and run the certification drops through it (fmpy)"
	@echo "make test       ruff check + pytest (a worker per core, each test file on one)"
	@echo "make lint       ruff check only"
	@echo "make bench      run every benchmarks/*.py"
	@echo "make plots      regenerate the README's figures and tables under docs/ (~1 h)"
	@echo "make venv       create $(VENV) and install the package (pip install -e '.[dev]')"
	@echo "make clean      remove build outputs and caches (keeps $(VENV))"
	@echo "make distclean  clean, and remove $(VENV)"

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --disable-pip-version-check -q -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python build_fmu.py
	$(BIN)/python examples/certification_drop.py --no-plot

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/pytest -q -n auto --dist loadfile

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	@set -e; found=0; for f in benchmarks/*.py; do \
		[ -e "$$f" ] || continue; found=1; \
		echo "== $$f"; $(BIN)/python "$$f"; \
	done; \
	if [ $$found -eq 0 ]; then echo "make bench: no benchmarks/*.py found" >&2; exit 1; fi

plots: $(STAMP)
	rm -rf $(PLOT_DIR) && mkdir -p $(PLOT_DIR) docs/sweep docs/montecarlo docs/loop_table5 \
		docs/loop_table5_seed_law
	$(BIN)/headform validate --plot docs/pulse_376mm.png
	$(BIN)/headform sweep --matrix seed --out $(PLOT_DIR)/sweep --no-progress
	cp $(PLOT_DIR)/sweep/sensitivity.csv $(PLOT_DIR)/sweep/sensitivity_tables.md \
		$(PLOT_DIR)/sweep/sensitivity_bars.png docs/sweep/
	for h in adult child; do \
		$(BIN)/headform montecarlo --headform $$h -n 1000 --out $(PLOT_DIR)/mc_$$h --no-progress \
		&& cp $(PLOT_DIR)/mc_$$h/montecarlo_$$h.md $(PLOT_DIR)/mc_$$h/montecarlo_$$h*.png \
			docs/montecarlo/ || exit 1; \
	done
	$(BIN)/headform loop examples/data/seed_table5 --out $(PLOT_DIR)/loop_table5
	cp $(PLOT_DIR)/loop_table5/report.md $(PLOT_DIR)/loop_table5/report.json \
		$(PLOT_DIR)/loop_table5/*.png docs/loop_table5/
	$(BIN)/headform loop examples/data/seed_table5 --base-law mooney_rivlin_prony \
		--out $(PLOT_DIR)/loop_table5_seed_law
	cp $(PLOT_DIR)/loop_table5_seed_law/report.md $(PLOT_DIR)/loop_table5_seed_law/report.json \
		$(PLOT_DIR)/loop_table5_seed_law/*.png docs/loop_table5_seed_law/
	$(BIN)/python examples/identification_study.py docs/identification
	$(BIN)/python examples/model_form_spread.py docs/model_form_spread
	$(BIN)/python examples/flow_exponent_study.py docs/flow_exponent
	$(BIN)/python examples/mesh_refinement_study.py docs/mesh_refinement
	$(BIN)/python examples/mesh_convergence_study.py docs/mesh_convergence
	$(BIN)/python examples/lab_response_analysis.py docs/lab_response
	$(BIN)/python examples/support_hypothesis.py docs/support_hypothesis
	$(BIN)/python examples/loop_independent_study.py docs/loop_independent

clean:
	rm -rf build dist out .pytest_cache .ruff_cache fmu_src/*.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +
	find . -path ./$(VENV) -prune -o \( -name '*.nbi' -o -name '*.nbc' \) -type f -exec rm -f {} +

distclean: clean
	rm -rf $(VENV)
