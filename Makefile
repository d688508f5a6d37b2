# meso_macro (mmc).  `make demo` and `make test` set everything up on a fresh Debian machine:
# system libraries (tools/sysdeps.sh), a .venv with the package installed editable, then run.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.mmc-installed
OUT    := results

.PHONY: install sysdeps test demo bench accuracy accuracy-doc paper sweep clean help

help:
	@echo "make demo      install, then run the whole loop on configs/quick.yaml into $(OUT)/demo"
	@echo "make test      install, then run the test suite"
	@echo "make bench     run the speed benchmarks in bench/ (tables + JSON in bench/out)"
	@echo "make paper     the paper's study end to end into $(OUT)/paper"
	@echo "make paper-rate  friction in time (configs/paper-rz*-rate.yaml) into $(OUT)/paper/rate (part of make paper)"
	@echo "make accuracy  run the accuracy studies (bench/results/*.json), then make accuracy-doc"
	@echo "make accuracy-doc  docs/accuracy.md + figures + meso_macro/presets.json from bench/results"
	@echo "make sweep     SWEEP=configs/sweeps/quick.yaml CORES=2: a sweep with Snakemake + mmc report"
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
	@echo "demo outputs: $(DEMO)/{nft,fit,fem,loc}.h5, $(DEMO)/fem_fields.xdmf (ParaView), $(DEMO)/figures/*.png"

# bench/README.md: every script runs as a module from the repository root (python -m bench.X)
bench: $(STAMP)
	$(BIN)/python -m bench.nft
	$(BIN)/python -m bench.fem
	$(BIN)/python -m bench.sweep

# the accuracy studies (bench/studies) -> bench/results/*.json, then the document from them.
# STUDIES="meso fit": only those; ACCURACY_FLAGS=--quick: their shorter sweeps.
STUDIES ?=
accuracy: $(STAMP)
	MMC_BENCH_PAPER_DIR=$(P) $(BIN)/python -m bench.studies $(STUDIES) $(ACCURACY_FLAGS)
	$(BIN)/python -m bench.accuracy_doc

# docs/accuracy.md, docs/accuracy/*.png and meso_macro/presets.json (quoted by `mmc <stage>
# --help`) from the committed bench/results/*.json; no study is rerun
accuracy-doc: $(STAMP)
	$(BIN)/python -m bench.accuracy_doc

clean:
	rm -rf $(OUT) bench/out .pytest_cache
	find . -name __pycache__ -prune -exec rm -rf {} +

# ---------------------------------------------------------------------------------------------
# The paper's study (Ozaki et al. 2020): make rules on the artifacts, so only stale stages rerun;
# safe with -j2.  Ends with results/paper/report.md.
P   := $(OUT)/paper
MMC := $(BIN)/mmc
RZ  := rz20 rz56
FEM_RUNS := $(P)/fem-rz20-p0.25.h5 $(P)/fem-rz20-p0.35.h5 $(P)/fem-rz20-p0.45.h5 \
            $(P)/fem-rz56-p0.25.h5 $(P)/fem-rz56-p0.35.h5
LOC_RUNS := $(P)/loc-rz20-p0.25-center.h5 $(P)/loc-rz20-p0.45-center.h5 \
            $(P)/loc-rz20-p0.35-center.h5 $(P)/loc-rz56-p0.35-center.h5 \
            $(P)/loc-rz20-p0.45-points.h5 $(P)/loc-rz20-p0.45-zone.h5

paper: $(P)/report.md

$(P)/nft-%.h5: configs/paper-%.yaml $(STAMP)
	@mkdir -p $(P)
	$(MMC) nft $< -o $@ -q

$(P)/fit-%.h5: configs/paper-%.yaml $(P)/nft-%.h5
	$(MMC) fit $< --nft $(P)/nft-$*.h5 -o $@ -q

# fem-<rz>-p<press>.h5
.SECONDEXPANSION:
$(P)/fem-%.h5: configs/paper-$$(word 1,$$(subst -p, ,$$*)).yaml $(P)/fit-$$(word 1,$$(subst -p, ,$$*)).h5
	$(MMC) fem $< --fit $(word 2,$^) --set fem.press=$(word 2,$(subst -p, ,$*)) -o $@ -q --resume

$(P)/loc-%-center.h5: configs/paper-$$(word 1,$$(subst -p, ,$$*)).yaml $(P)/fem-%.h5 $(P)/nft-$$(word 1,$$(subst -p, ,$$*)).h5
	$(MMC) localize $< --fem $(word 2,$^) --nft $(word 3,$^) --point center=0,0 -o $@ -q

# three points along x toward the edge of the contact zone (paper's nodes (i)-(iii)), and the
# real-contact-ratio field over every contact node
$(P)/loc-%-points.h5: configs/paper-$$(word 1,$$(subst -p, ,$$*)).yaml $(P)/fem-%.h5 $(P)/nft-$$(word 1,$$(subst -p, ,$$*)).h5
	$(MMC) localize $< --fem $(word 2,$^) --nft $(word 3,$^) --point i=0,0 --point ii=1.0,0 \
	  --point iii=1.8,0 --all-nodes -o $@ -q

# the whole contact zone tiled with the surface (localize.mode zone): one real-contact
# image of the zone at A, B, C beside the FE pressure, and the zone force against the FE force
$(P)/loc-%-zone.h5: configs/paper-$$(word 1,$$(subst -p, ,$$*)).yaml $(P)/fem-%.h5 $(P)/nft-$$(word 1,$$(subst -p, ,$$*)).h5
	$(MMC) localize $< --fem $(word 2,$^) --nft $(word 3,$^) --point center=0,0 \
	  --set localize.mode=zone -o $@ -q

# The paper's study again on the BEM mesoscale (docs/bem.md): both surfaces' NFTs on
# configs/paper-<rz>-bem.yaml, their fits, the same FE runs on the BEM-fitted laws and the
# localizations on the BEM surface (point mode: the zone and the all-nodes field stay GW's), in
# $(P)/bem/; the report's section 6 decides every tendency again on them.
PB := $(P)/bem
BEM_RUNS := $(addprefix $(PB)/nft-,$(addsuffix .h5,$(RZ))) \
            $(addprefix $(PB)/fit-,$(addsuffix .h5,$(RZ))) \
            $(subst $(P)/,$(PB)/,$(FEM_RUNS)) \
            $(PB)/loc-rz20-p0.25-center.h5 $(PB)/loc-rz20-p0.45-center.h5 \
            $(PB)/loc-rz20-p0.35-center.h5 $(PB)/loc-rz56-p0.35-center.h5 \
            $(PB)/loc-rz20-p0.45-points.h5

.PHONY: paper-bem
paper-bem: $(BEM_RUNS)

$(PB)/nft-%.h5: configs/paper-%-bem.yaml $(STAMP)
	@mkdir -p $(PB)
	$(MMC) nft $< -o $@ -q

$(PB)/fit-%.h5: configs/paper-%-bem.yaml $(PB)/nft-%.h5
	$(MMC) fit $< --nft $(PB)/nft-$*.h5 -o $@ -q

$(PB)/fem-%.h5: configs/paper-$$(word 1,$$(subst -p, ,$$*))-bem.yaml $(PB)/fit-$$(word 1,$$(subst -p, ,$$*)).h5
	$(MMC) fem $< --fit $(word 2,$^) --set fem.press=$(word 2,$(subst -p, ,$*)) -o $@ -q --resume

$(PB)/loc-%-center.h5: configs/paper-$$(word 1,$$(subst -p, ,$$*))-bem.yaml $(PB)/fem-%.h5 $(PB)/nft-$$(word 1,$$(subst -p, ,$$*)).h5
	$(MMC) localize $< --fem $(word 2,$^) --nft $(word 3,$^) --point center=0,0 -o $@ -q

$(PB)/loc-%-points.h5: configs/paper-$$(word 1,$$(subst -p, ,$$*))-bem.yaml $(PB)/fem-%.h5 $(PB)/nft-$$(word 1,$$(subst -p, ,$$*)).h5
	$(MMC) localize $< --fem $(word 2,$^) --nft $(word 3,$^) --point i=0,0 --point ii=1.0,0 \
	  --point iii=1.8,0 -o $@ -q

# Friction in time (docs/rate.md): configs/paper-rz20-rate.yaml's NFT and fit once, the FE at
# press $(RATE_PRESS) mm at the plate velocities $(RATE_V) mm/s (fem.dt = 0.01 mm / v: the same
# 100 steps per mm of slide), one slide-hold-slide FE with holds of 1, 10, 100 and 1000 s at
# the config's velocity, and the centre node localized in time under it; into $(P)/rate/, then
# the report (its section 7).  Part of `make paper` (its wall time: docs/rate.md); no
# displacement fields (fem.field_every 0).
PR         := $(P)/rate
RATE_CFG   := configs/paper-rz20-rate.yaml
RATE_PRESS := 0.35
RATE_V     := 0.01 0.1 1 10
# The paper's seven tendencies again with rate effects on, at the paper's velocity: both
# surfaces (configs/paper-<rz>-rate.yaml), the FE and localization runs the tendencies read,
# named as in $(P)/, in $(PR)/tend/ (the smoother surface's NFT and fit are copies of
# $(PR)/nft.h5 and fit.h5: the same config).
PT         := $(PR)/tend
RATE_TEND  := $(PT)/nft-rz20.h5 $(PT)/nft-rz56.h5 $(PT)/fit-rz20.h5 $(PT)/fit-rz56.h5 \
              $(PT)/fem-rz20-p0.25.h5 $(PT)/fem-rz20-p0.35.h5 $(PT)/fem-rz20-p0.45.h5 \
              $(PT)/fem-rz56-p0.25.h5 $(PT)/fem-rz56-p0.35.h5 \
              $(PT)/loc-rz20-p0.25-center.h5 $(PT)/loc-rz20-p0.45-center.h5 \
              $(PT)/loc-rz20-p0.35-center.h5 $(PT)/loc-rz56-p0.35-center.h5 \
              $(PT)/loc-rz20-p0.45-points.h5
RATE_RUNS  := $(PR)/nft.h5 $(PR)/fit.h5 $(foreach v,$(RATE_V),$(PR)/fem-v$(v).h5) \
              $(PR)/fem-shs.h5 $(PR)/loc-shs-center.h5 $(RATE_TEND)

.PHONY: paper-rate
paper-rate: $(RATE_RUNS)
	$(BIN)/python -m meso_macro.paper $(P)
	@echo "report: $(P)/report.md (section 7: friction in time)"

$(PR)/nft.h5: $(RATE_CFG) $(STAMP)
	@mkdir -p $(PR)
	$(MMC) nft $< -o $@ -q

$(PR)/fit.h5: $(RATE_CFG) $(PR)/nft.h5
	$(MMC) fit $< --nft $(PR)/nft.h5 -o $@ -q

$(PR)/fem-v%.h5: $(RATE_CFG) $(PR)/fit.h5
	$(MMC) fem $< --fit $(PR)/fit.h5 --set fem.press=$(RATE_PRESS) --set fem.velocity=$* \
	  --set fem.dt=$$(awk 'BEGIN{print 0.01/$*}') --set fem.field_every=0 -o $@ -q --resume

$(PR)/fem-shs.h5: $(RATE_CFG) $(PR)/fit.h5
	$(MMC) fem $< --fit $(PR)/fit.h5 --set fem.press=$(RATE_PRESS) \
	  --set fem.protocol=slide_hold_slide --set 'fem.holds=[1, 10, 100, 1000]' \
	  --set fem.field_every=0 -o $@ -q --resume

$(PR)/loc-shs-center.h5: $(RATE_CFG) $(PR)/fem-shs.h5 $(PR)/nft.h5
	$(MMC) localize $< --fem $(PR)/fem-shs.h5 --nft $(PR)/nft.h5 --point center=0,0 -o $@ -q

$(PT)/nft-rz20.h5: $(PR)/nft.h5
	@mkdir -p $(PT)
	cp $< $@

$(PT)/fit-rz20.h5: $(PR)/fit.h5
	@mkdir -p $(PT)
	cp $< $@

$(PT)/nft-rz56.h5: configs/paper-rz56-rate.yaml $(STAMP)
	@mkdir -p $(PT)
	$(MMC) nft $< -o $@ -q

$(PT)/fit-rz56.h5: configs/paper-rz56-rate.yaml $(PT)/nft-rz56.h5
	$(MMC) fit $< --nft $(PT)/nft-rz56.h5 -o $@ -q

$(PT)/fem-%.h5: configs/paper-$$(word 1,$$(subst -p, ,$$*))-rate.yaml $(PT)/fit-$$(word 1,$$(subst -p, ,$$*)).h5
	$(MMC) fem $< --fit $(word 2,$^) --set fem.press=$(word 2,$(subst -p, ,$*)) \
	  --set fem.field_every=0 -o $@ -q --resume

$(PT)/loc-%-center.h5: configs/paper-$$(word 1,$$(subst -p, ,$$*))-rate.yaml $(PT)/fem-%.h5 $(PT)/nft-$$(word 1,$$(subst -p, ,$$*)).h5
	$(MMC) localize $< --fem $(word 2,$^) --nft $(word 3,$^) --point center=0,0 -o $@ -q

$(PT)/loc-%-points.h5: configs/paper-$$(word 1,$$(subst -p, ,$$*))-rate.yaml $(PT)/fem-%.h5 $(PT)/nft-$$(word 1,$$(subst -p, ,$$*)).h5
	$(MMC) localize $< --fem $(word 2,$^) --nft $(word 3,$^) --point i=0,0 --point ii=1.0,0 \
	  --point iii=1.8,0 -o $@ -q

$(P)/report.md: $(addprefix $(P)/nft-,$(addsuffix .h5,$(RZ))) $(addprefix $(P)/fit-,$(addsuffix .h5,$(RZ))) $(FEM_RUNS) $(LOC_RUNS) $(BEM_RUNS) $(RATE_RUNS)
	$(BIN)/python -m meso_macro.paper $(P)
	@echo "report: $@"

# the representative-area and law-forms studies of `make accuracy` read the paper run at
# press 0.45 mm
accuracy: $(P)/fem-rz20-p0.45.h5 $(P)/nft-rz20.h5 $(P)/loc-rz20-p0.45-points.h5

# ---------------------------------------------------------------------------------------------
# A sweep (docs/sweeps.md): `make sweep SWEEP=configs/sweeps/paper.yaml CORES=2` runs the sweep
# file with Snakemake's local executor into results/sweeps/<name>, then `mmc report` (tables +
# trend figures) even when some variants failed; the exit code is the sweep's.
SWEEP     ?= configs/sweeps/quick.yaml
SWEEP_DIR ?= $(OUT)/sweeps/$(basename $(notdir $(SWEEP)))
CORES     ?= 2

sweep: $(STAMP)
	@$(BIN)/mmc sweep $(SWEEP) -d $(SWEEP_DIR) --cores $(CORES); rc=$$?; \
	  $(BIN)/mmc report $(SWEEP_DIR) && exit $$rc
