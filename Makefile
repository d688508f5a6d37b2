# meso_macro (mmc).  `make demo` and `make test` set everything up on a fresh Debian machine:
# system libraries (tools/sysdeps.sh), a .venv with the package installed editable, then run.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.mmc-installed
OUT    := results

.PHONY: install sysdeps test demo bench accuracy paper clean help

help:
	@echo "make demo      install, then run the whole loop on configs/quick.yaml into $(OUT)/demo"
	@echo "make test      install, then run the test suite"
	@echo "make bench     run the benchmarks in bench/ (tables + JSON in bench/out)"
	@echo "make paper     the paper's study end to end into $(OUT)/paper"
	@echo "make clean     remove results and caches (keeps .venv)"

install: $(STAMP)

sysdeps:
	@bash tools/sysdeps.sh

$(STAMP): pyproject.toml tools/sysdeps.sh
	@bash tools/sysdeps.sh
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --disable-pip-version-check --upgrade pip
	$(BIN)/python -m pip install -q --disable-pip-version-check -e '.[test]'
	@# CHOLMOD: fast sparse Cholesky.  Optional: without it mmc falls back to SciPy's SuperLU.
	@$(BIN)/python -c "import sksparse.cholmod" 2>/dev/null || \
	  $(BIN)/python -m pip install -q --disable-pip-version-check 'scikit-sparse==0.4.16' || \
	  echo "warning: scikit-sparse (CHOLMOD) not installed; fem falls back to SciPy SuperLU (slow)"
	@$(BIN)/python -c "import gmsh, numba, h5py, meshio" && touch $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q

DEMO := $(OUT)/demo
demo: $(STAMP)
	@mkdir -p $(DEMO)
	$(BIN)/mmc nft configs/quick.yaml -o $(DEMO)/nft.h5
	$(BIN)/mmc fit configs/quick.yaml --nft $(DEMO)/nft.h5 -o $(DEMO)/fit.h5
	$(BIN)/mmc fem configs/quick.yaml --fit $(DEMO)/fit.h5 -o $(DEMO)/fem.h5
	$(BIN)/mmc localize configs/quick.yaml --fem $(DEMO)/fem.h5 --nft $(DEMO)/nft.h5 -o $(DEMO)/loc.h5
	$(BIN)/mmc plot $(DEMO)/nft.h5 $(DEMO)/fit.h5 $(DEMO)/fem.h5 $(DEMO)/loc.h5 -d $(DEMO)/figures
	@echo "demo outputs: $(DEMO)/{nft,fit,fem,loc}.h5, $(DEMO)/fem.xdmf (ParaView), $(DEMO)/figures/*.png"

bench: $(STAMP)
	$(BIN)/python bench/nft.py
	$(BIN)/python bench/law.py
	$(BIN)/python bench/fem.py

clean:
	rm -rf $(OUT) bench/out .pytest_cache
	find . -name __pycache__ -prune -exec rm -rf {} +
