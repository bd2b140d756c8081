# The project's verbs. File-based: `make` redoes only what is missing or stale.
#
#   make figures   the study: DEM records (run only if missing) -> fits -> figures + report + FINDINGS.md
#   make test      setup, then the whole pytest suite (fracosc, analysis, real YADE runs)
#   make test-fast the inner loop: the suite without the `slow` and `yade` tests (under 1 min)
#   make dem       the full c* sweep through the Dask sweep runner (skips complete cases)
#   make transition  the multi-seed transition campaign (hours; resumes where it stopped)
#   make bridge-model  the bridge-model campaign: wall bridges, constant-volume bridges, vibration (hours; resumes)
#   make jenike-outlet  P(arch) against the outlet width at three c* K (Jenike vs DEM; hours; resumes)
#   make jenike-shear   the shear series Jenike's side reads, JOBS at a time (part of jenike-outlet; resumes)
#   make jenike-known   the cohesionless known answer on packing seeds 2-5 (about 4 h of CPU; resumes);
#                       make jenike-known-b100 the same in a 100 mm box, seeds 1-3 (about 5 h)
#                       make jenike-loci-b100 the c* K 11.25 material's loci in the 100 mm box, seeds 1-3 (3.5 h)
#                       make jenike-known-adhesion the constant-adhesion one against Rumpf (45 min)
#   make jenike-designs Jenike on the four bridge-model designs at c* K 10.5 (about 1.8 h)
#   make status    how far each campaign table is: its cases per state and the CPU-h left (no DEM)
#   make bench     speed/accuracy/coverage tables of fracosc, case-cost and dt tables, DEM scene bench
#   make setup     install what is missing (Debian's yade, the fracosc package + extras)
#   make slurm-test     install slurm-wlm + munge, run the sweep through a local one-node Slurm cluster
#   make paraview-test  install paraview + xvfb, render a short VTK series with ParaView and check it
#
# Variables: PYTHON (the interpreter that makes the venv, default python3),
#            VENV (default .venv), JOBS (parallel DEM cases, default 2).

SHELL      := /bin/bash
PYTHON     ?= python3
VENV       ?= .venv
PY         := $(VENV)/bin/python
# every YADE run: yade's launcher imported as a module, with no telnet console or XML-RPC server
YADE       ?= yade_scripts/yade-noremote
YADE_BATCH ?= yade-batch
JOBS       ?= 2
# OpenMP threads that wait for work sleep instead of spinning: one case on 2 threads otherwise burns
# the second core while it waits (bench/dem_threads.py; one-thread runs are unaffected)
export OMP_WAIT_POLICY ?= PASSIVE
# fracosc coverage table in make bench: the full grid (--rows all) at 100 replicates takes hours
COVERAGE_ROWS       ?= quick
COVERAGE_REPLICATES ?= 100
REPO       := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))

SWEEP_TABLE := yade_scripts/sweep.table
SILO        := yade_scripts/silo.py
# Case names come from the sweep table's `description` column (one record per case), read by the
# one table reader (yade_scripts/case_io.py, standard library only: any python3).
CASES       := $(shell [ -f $(SWEEP_TABLE) ] && $(PYTHON) yade_scripts/case_io.py cases $(SWEEP_TABLE))
RECORDS     := $(foreach c,$(CASES),results/dem/$(c)/meta.json)

.PHONY: all figures test test-fast dem transition bridge-model status jenike-outlet bench setup clean-figures help slurm-setup slurm-test paraview-setup paraview-test
.DEFAULT_GOAL := figures

all: figures

help:
	@sed -n '2,17p' Makefile

# --- setup: idempotent; installs only what is missing -------------------------
# Debian's yade (+ its python3-numpy/scipy) through apt-get; the project's own tools
# (pytest, analysis, the sweep runner, fracosc) in a project virtual environment
# $(VENV) made by $(PYTHON) -m venv, so nothing is pip-installed into a system
# interpreter (Debian's python3 refuses that: PEP 668). Every target runs $(PY).
# The stamp lives inside the venv: deleting .venv redoes the setup.
SETUP_STAMP := $(VENV)/.stamp-setup
DEB_PKGS    := yade python3-numpy python3-scipy python3-venv

setup: $(SETUP_STAMP)
$(SETUP_STAMP): pyproject.toml
	@missing=$$(for p in $(DEB_PKGS); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
	if [ -z "$$missing" ]; then \
	  echo "setup: Debian packages present ($(DEB_PKGS))"; \
	elif [ "$$(id -u)" != 0 ]; then \
	  echo "setup: missing Debian packages: $$missing; run as root or: sudo apt-get install $$missing" >&2; exit 1; \
	else \
	  echo "setup: apt-get install $$missing"; \
	  export DEBIAN_FRONTEND=noninteractive; \
	  apt-get update -qq && apt-get install -y -qq $$missing >/dev/null || exit 1; \
	fi
	@if [ ! -x $(PY) ]; then \
	  echo "setup: $(PYTHON) -m venv $(VENV)  ($$($(PYTHON) -c 'import sys; print(sys.executable, sys.version.split()[0])'))"; \
	  $(PYTHON) -m venv $(VENV) || { echo "setup: '$(PYTHON) -m venv' failed (Debian: apt-get install python3-venv)" >&2; exit 1; }; \
	fi
	@echo "setup: $(PY) -m pip install -e '.[test]' (numpy, scipy, matplotlib, pytest, hypothesis, dask)"
	@$(PY) -m pip install -q --disable-pip-version-check -e '.[test]' || exit 1
	@$(PY) -c 'import sys, fracosc; sys.exit(not fracosc.__file__.startswith("$(REPO)/"))' \
	  || { echo "setup: $(PY) does not import fracosc from $(REPO)" >&2; exit 1; }
	@touch $@

# --- the study -----------------------------------------------------------------
# A DEM record is (re)made only when its meta.json is missing: one yade-batch run
# over the sweep table, whose script skips every case that is already complete.
ifneq ($(RECORDS),)
$(RECORDS) &: | $(SETUP_STAMP)
	$(MAKE) dem
endif

# Figures and report are remade when a record, the sweep table or the analysis /
# fracosc sources change (analysis reuses fits whose inputs are byte-identical). Each analysis
# output depends on the core, fracosc and every package of analysis/ its entry imports, whole
# (tests/test_makefile.py checks this against the import graph: touching a module rebuilds every
# output that imports it).
ANALYSIS_CORE  := $(wildcard analysis/__init__.py analysis/core/*.py fracosc/*.py)
analysis_pkgs   = $(ANALYSIS_CORE) $(foreach p,$(1),$(wildcard analysis/$(p)/*.py))
# (every entry lists the alpha package: each study fits eq. (8) or reads its fits)
ANALYSIS_SRC   := analysis/__main__.py $(call analysis_pkgs,sweep transition alpha)
DEM_INPUTS     := $(wildcard results/dem/*/record.csv results/dem/*/meta.json results/dem/*/wall_stress.csv) results/bridge/two_spheres.json \
                  $(wildcard results/transition/*/meta.json results/transition/*/snapshots.npz results/dry-sensitivity/*/meta.json)
FIGURE_NAMES   := fig4_bcrit fig5_wall_stress fig6_dry_discharge fig7_height_loss fig8_alpha_lambda early_warning fig_bridge_force
PNG_ONLY       := $(if $(wildcard results/transition/*/snapshots.npz),fig_snapshots fig_velocity_profile)
FIGURE_OUTPUTS := results/fits.json results/report.md $(foreach f,$(FIGURE_NAMES),figures/$(f).png figures/$(f).pdf) \
                  $(foreach f,$(PNG_ONLY),figures/$(f).png)

BRIDGE_OUTPUTS := results/bridge_model_summary.json results/bridge_model.md figures/fig_bridge_model_map.png figures/fig_bridge_model_alpha.png
FINDINGS := results/FINDINGS.md results/claims.csv figures/fig_answer.png figures/fig_answer.pdf
JENIKE_OUTPUTS := results/jenike_summary.json results/jenike.md figures/fig_jenike.png

figures: $(FIGURE_OUTPUTS) $(BRIDGE_OUTPUTS) $(FINDINGS) $(JENIKE_OUTPUTS)
	@echo "figures: current: results/FINDINGS.md, results/report.md, results/fits.json, figures/{$(FIGURE_NAMES)}.{png,pdf}, results/bridge_model.md, results/jenike.md, figures/fig_jenike.png"

# Jenike's flow properties of the DEM material and b_crit (analysis/jenike), from the yield-locus tests.
$(JENIKE_OUTPUTS) &: $(wildcard results/shear/jenike-*/*/*/*/meta.json results/shear/jenike-wall*/*/*/meta.json) \
                     $(wildcard results/jenike-outlet/*/meta.json results/transition/*/meta.json) results/shear/summary.json \
                     results/bridge_model_summary.json yade_scripts/tables/jenike-outlet.table \
                     $(call analysis_pkgs,jenike alpha findings paper_protocol bridge_model) | $(SETUP_STAMP)
	$(PY) -m analysis.jenike --shear results/shear --results results --figures figures

# The bridge-model study (results/bridge-model/README.md): verdicts, cells, intermittency, cost.
$(BRIDGE_OUTPUTS) &: $(wildcard results/bridge-model/*/meta.json results/transition/*/meta.json yade_scripts/tables/bridge-model-*.table) \
                     $(call analysis_pkgs,bridge_model alpha) | $(SETUP_STAMP)
	$(PY) -m analysis.bridge_model --results results --figures figures

# The study's answer on one page, from the claims table (analysis/findings/claims.py) over the generated summaries
$(FINDINGS) &: $(FIGURE_OUTPUTS) $(BRIDGE_OUTPUTS) $(JENIKE_OUTPUTS) $(call analysis_pkgs,findings alpha paper_protocol bridge_model) \
             $(wildcard results/paper-protocol/*/meta.json results/paper-protocol/*/record.csv) | $(SETUP_STAMP)
	$(PY) -m analysis.findings --results results --figures figures --readme README.md

# Some records were made under an older scene physics (case_io.PHYSICS_VERSION); rerunning
# them is hours of DEM: a record stale for a stated reason (yade_scripts/physics_history.json) is used and listed.
# (report.md's index quotes the bridge-model and Jenike summaries: they come first)
$(FIGURE_OUTPUTS) &: $(RECORDS) $(DEM_INPUTS) $(ANALYSIS_SRC) $(SWEEP_TABLE) results/bridge_model_summary.json \
                     results/jenike_summary.json results/shear/summary.json | $(SETUP_STAMP)
	$(PY) -m analysis --results results --figures figures

# An interrupted build (Ctrl-C, SIGTERM) never deletes a committed output: make removes the
# targets of an interrupted recipe, and the analysis publishes each output by a rename, so
# without this a signal during publishing would delete the committed report and figures.
.PRECIOUS: $(FIGURE_OUTPUTS) $(BRIDGE_OUTPUTS) $(RECORDS) $(FINDINGS) $(JENIKE_OUTPUTS)

# The sweep runner (dask.distributed LocalCluster, one single-threaded worker per job) skips
# complete cases, never writes a case twice or half, and exits non-zero naming every failed
# case (yade-batch exits 0 when every job failed). A cluster: see yade_scripts/SWEEP.md.
dem: $(SETUP_STAMP)
	@test -f $(SILO) -a -f $(SWEEP_TABLE) || { echo "dem: $(SILO) or $(SWEEP_TABLE) does not exist yet; nothing can be run"; exit 1; }
	$(PY) yade_scripts/sweep.py run $(SWEEP_TABLE) --out results/dem --workers $(JOBS)

# The transition campaign: K = 1 at every c* x 5 seeds, the regime map over the bridge force
# factor K, the dry-T_d sensitivity; staged so that a stopped campaign covers every part.
transition: $(SETUP_STAMP)
	PY=$(PY) sh yade_scripts/tables/transition.sh --workers $(JOBS)

# How far each campaign is: the last line of `sweep.py status` for every campaign table, read against the
# folder its stage script (transition.sh, bridge_model.sh) or make target writes to.
.PHONY: status
status: $(SETUP_STAMP)
	@for t in yade_scripts/tables/*.table; do n=$$(basename $$t .table); \
	  case $$n in dry-sensitivity-*) o=results/dry-sensitivity;; transition-*) o=results/transition;; \
	    bridge-model-*) o=results/bridge-model;; jenike-outlet) o=results/jenike-outlet;; *) continue;; esac; \
	  printf '%-34s %s\n' "$$n" "$$($(PY) yade_scripts/sweep.py status $$t --out $$o | tail -n 1)" || exit 1; done

# The bridge-model campaign (results/bridge-model/README.md: designs, criteria, plan), stage by stage.
bridge-model: $(SETUP_STAMP)
	PY=$(PY) sh yade_scripts/tables/bridge_model.sh --workers $(JOBS)

# Jenike against the DEM: the outlet-width campaign (yade_scripts/tables/jenike-outlet.table), and the
# shear tests Jenike's side reads (complete tests are skipped): the yield loci of the cohesionless packing
# (the procedure's known answer), of the scene's material at the outlet campaign's c* K = 7.5, 11.25 and
# 15 (c* 0.75, K 10, 15, 20), and the wall yield loci of the dry packing and of those three materials
# (the scene's dry wall; about 3 x 3 min each).
JENIKE_LOADS := --preshear-kg 0.183 0.367 0.55
JENIKE_WALL  := --loads 0.183 0.367 0.55 --box-mm 60 --travel-mm 10 --v-mm-s 5 --height-mm 30
# The shear series are independent (one tag each, one test at a time inside a series): `jenike-shear`
# runs JOBS of them side by side, so both cores work (the outlet sweep first, never beside them).
# The wet materials' loci also on packing seeds JENIKE_FF_SEEDS (tags jenike-sch-K<K>-s<N>, pooled with seed 1 by
# analysis/jenike/compute.py): the cohesionless seeds scatter by about 0.6 kPa in sigma_c per locus from packing to
# packing, as much as the wet materials' sigma_c exceeds it, so one packing cannot carry b_crit's uncertainty.
JENIKE_K     := 10 15 20
JENIKE_FF_SEEDS := 2 3
JENIKE_FF    := $(foreach K,$(JENIKE_K),$(foreach s,$(JENIKE_FF_SEEDS),jenike-loci-K$(K)-s$(s)))
JENIKE_SHEAR := jenike-loci-dry $(addprefix jenike-loci-K,$(JENIKE_K)) jenike-wall-dry $(addprefix jenike-wall-K,$(JENIKE_K)) \
                $(JENIKE_FF)
jenike-outlet: $(SETUP_STAMP)
	$(PY) yade_scripts/sweep.py run yade_scripts/tables/jenike-outlet.table --out results/jenike-outlet --workers $(JOBS)
	$(MAKE) jenike-outlet-mixed
	$(MAKE) -j$(JOBS) jenike-shear
# Seeds 6-10 where a width's first 5 seeds have mixed outcomes (the rule in the table's header): the rows come
# from the records (python -m analysis.jenike --followups) into a temporary table; every record keeps its inputs.
.PHONY: jenike-outlet-mixed
jenike-outlet-mixed: $(SETUP_STAMP)
	@t=$$(mktemp --suffix=.table) || exit 1; trap 'rm -f '$$t EXIT; \
	$(PY) -m analysis.jenike --followups yade_scripts/tables/jenike-outlet.table > $$t || exit 1; \
	if [ $$(grep -c . $$t) -gt 1 ]; then cat $$t; \
	  $(PY) yade_scripts/sweep.py run $$t --out results/jenike-outlet --workers $(JOBS); \
	else echo "jenike-outlet-mixed: no width with mixed outcomes needs more seeds"; fi
# The known answer with the packing as the replicate: seeds 2-5 of the cohesionless packing (seed 1 is the
# jenike-dry and low-dry series), each a yield-locus series and a direct-shear peak series in the same box at
# the same stresses (about 55 min of CPU a seed); analysis/jenike/compute.py pools <tag>-s<N> with <tag>.
JENIKE_SEEDS := 2 3 4 5
JENIKE_LOW   := --box-mm 60 --height-mm 30 --travel-mm 10 --v-mm-s 5 --loads 0.183 0.367 0.55
JENIKE_KNOWN := $(addprefix jenike-known-s,$(JENIKE_SEEDS))
.PHONY: jenike-known $(JENIKE_KNOWN)
jenike-known: $(JENIKE_KNOWN)
	$(PY) yade_scripts/calibration.py summarize
# The second known case: a constant adhesion (hertz-adhesion, c* = 1, factor 10) against Rumpf's estimate
# (results/shear/README.md; about 45 min of CPU)
.PHONY: jenike-known-adhesion
jenike-known-adhesion: $(SETUP_STAMP)
	$(PY) yade_scripts/calibration.py yield-loci --tag jenike-adh-F10 --cstar 1 --law hertz-adhesion --force-factor 10 $(JENIKE_LOADS)
$(JENIKE_KNOWN): jenike-known-s%: $(SETUP_STAMP)
	$(PY) yade_scripts/calibration.py yield-loci --tag jenike-dry-s$* --cstar 0 --seed $* $(JENIKE_LOADS)
	$(PY) yade_scripts/calibration.py run --tag low-dry-s$* --cstar 0 --seed $* $(JENIKE_LOW)
# The same known answer in a 100 mm box (about 14 Sauter diameters against 8.6), at the same stresses (loads x
# (100/60)^2), height, travel and speed, on packing seeds 1-3 (about 1.6 h of CPU a seed): separates a box
# artefact from the procedure (results/shear/README.md). Tags jenike-dry-b100[-s<N>], low-dry-b100[-s<N>].
JENIKE_B100_SEEDS := 1 2 3
JENIKE_B100 := $(addprefix jenike-known-b100-s,$(JENIKE_B100_SEEDS))
.PHONY: jenike-known-b100 $(JENIKE_B100)
jenike-known-b100: $(JENIKE_B100)
	$(PY) yade_scripts/calibration.py summarize
$(JENIKE_B100): jenike-known-b100-s%: $(SETUP_STAMP)
	$(PY) yade_scripts/calibration.py yield-loci --tag jenike-dry-b100$(if $(filter 1,$*),,-s$*) --cstar 0 --seed $* \
	  --box-mm 100 --preshear-kg 0.508 1.019 1.528
	$(PY) yade_scripts/calibration.py run --tag low-dry-b100$(if $(filter 1,$*),,-s$*) --cstar 0 --seed $* \
	  --box-mm 100 --height-mm 30 --travel-mm 10 --v-mm-s 5 --loads 0.508 1.019 1.528
# The wet material whose b_DEM lies inside the widths (c* K 11.25: K 15) in the 100 mm box too, where the
# cohesionless known answer is met (results/shear/README.md), at the same stresses, on packing seeds 1-3
# (about 70 min of CPU a seed). Tags jenike-sch-K15-b100[-s<N>].
JENIKE_B100_WET := $(addprefix jenike-loci-b100-K15-s,$(JENIKE_B100_SEEDS))
.PHONY: jenike-loci-b100 $(JENIKE_B100_WET)
jenike-loci-b100: $(JENIKE_B100_WET)
$(JENIKE_B100_WET): jenike-loci-b100-K15-s%: $(SETUP_STAMP)
	$(PY) yade_scripts/calibration.py yield-loci --tag jenike-sch-K15-b100$(if $(filter 1,$*),,-s$*) --cstar 0.75 \
	  --force-factor 15 --seed $* --box-mm 100 --preshear-kg 0.508 1.019 1.528
.PHONY: jenike-shear $(JENIKE_SHEAR)
jenike-shear: $(JENIKE_SHEAR)
jenike-loci-dry: $(SETUP_STAMP)
	$(PY) yade_scripts/calibration.py yield-loci --tag jenike-dry --cstar 0 $(JENIKE_LOADS)
$(addprefix jenike-loci-K,$(JENIKE_K)): jenike-loci-K%: $(SETUP_STAMP)
	$(PY) yade_scripts/calibration.py yield-loci --tag jenike-sch-K$* --cstar 0.75 --force-factor $* $(JENIKE_LOADS)
define jenike_ff_seed
.PHONY: jenike-loci-K$(1)-s$(2)
jenike-loci-K$(1)-s$(2): $$(SETUP_STAMP)
	$$(PY) yade_scripts/calibration.py yield-loci --tag jenike-sch-K$(1)-s$(2) --cstar 0.75 --force-factor $(1) --seed $(2) $$(JENIKE_LOADS)
endef
$(foreach K,$(JENIKE_K),$(foreach s,$(JENIKE_FF_SEEDS),$(eval $(call jenike_ff_seed,$(K),$(s)))))
jenike-wall-dry: $(SETUP_STAMP)
	$(PY) yade_scripts/calibration.py run --tag jenike-wall --cstar 0 --wall-plate $(JENIKE_WALL)
$(addprefix jenike-wall-K,$(JENIKE_K)): jenike-wall-K%: $(SETUP_STAMP)
	$(PY) yade_scripts/calibration.py run --tag jenike-wall-K$* --cstar 0.75 --force-factor $* --wall-plate $(JENIKE_WALL)

# The four bridge-model designs against Jenike at the Fig. 1 outlet: at c* K = 10.5 (c* 0.75, K 14), where each
# design has its 4-5 seeds (results/bridge_model.md), the Scholtes material (SD, SW) and the constant-volume one
# (VD, VW), each with its wall locus on a dry and a wet wall (about 1.8 h of CPU; the rule that reads them is
# in results/shear/README.md).
JENIKE_DESIGN_K := 14
JENIKE_DESIGNS  := jenike-loci-K$(JENIKE_DESIGN_K) jenike-loci-vcap-K$(JENIKE_DESIGN_K) \
                   $(foreach law,sch vcap,$(foreach w,dry wet,jenike-wall-$(law)-K$(JENIKE_DESIGN_K)-$(w)))
.PHONY: jenike-designs $(JENIKE_DESIGNS)
jenike-designs: $(JENIKE_DESIGNS)
jenike-loci-K$(JENIKE_DESIGN_K): $(SETUP_STAMP)
	$(PY) yade_scripts/calibration.py yield-loci --tag jenike-sch-K$(JENIKE_DESIGN_K) --cstar 0.75 \
	  --force-factor $(JENIKE_DESIGN_K) $(JENIKE_LOADS)
jenike-loci-vcap-K$(JENIKE_DESIGN_K): $(SETUP_STAMP)
	$(PY) yade_scripts/calibration.py yield-loci --tag jenike-vcap-K$(JENIKE_DESIGN_K) --cstar 0.75 \
	  --force-factor $(JENIKE_DESIGN_K) --law viscel-cap $(JENIKE_LOADS)
$(filter jenike-wall-%,$(JENIKE_DESIGNS)): jenike-wall-%: $(SETUP_STAMP)
	$(PY) yade_scripts/calibration.py run --tag jenike-wall-$(subst sch-,,$(subst -dry,,$*)) --cstar 0.75 \
	  --force-factor $(JENIKE_DESIGN_K) $(if $(findstring vcap,$*),--law viscel-cap) \
	  --walls $(lastword $(subst -, ,$*)) --wall-plate $(JENIKE_WALL)

# --- tests and benchmarks ------------------------------------------------------
# The suite on JOBS pytest-xdist workers, a test file per worker at a time (--dist loadfile: a file's
# module fixtures and its order stay in one process), the files in tests/conftest.py's order (longest
# first, --no-loadscope-reorder); TEST_ARGS= -p no:xdist runs it in one process.
TEST_ARGS ?= -n $(JOBS) --dist loadfile --no-loadscope-reorder
test: $(SETUP_STAMP)
	$(PY) -m pytest $(TEST_ARGS)

test-fast: $(SETUP_STAMP)
	$(PY) -m pytest -q -m "not slow and not yade" $(TEST_ARGS)

# --- the real Slurm and ParaView paths (never part of `make setup`) --------------
# Each installs its Debian packages when missing (root, apt-get), then runs its tests
# against the real thing; the tests skip with a reason when the packages are absent.
SLURM_PKGS    := slurm-wlm munge
PARAVIEW_PKGS := paraview python3-paraview xvfb
define apt_missing
missing=$$(for p in $(1); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
if [ -z "$$missing" ]; then \
  echo "$@: Debian packages present ($(1))"; \
elif [ "$$(id -u)" != 0 ]; then \
  echo "$@: missing Debian packages: $$missing; run as root or: sudo apt-get install $$missing" >&2; exit 1; \
else \
  echo "$@: apt-get install $$missing"; t0=$$(date +%s); \
  export DEBIAN_FRONTEND=noninteractive; \
  { apt-get update -qq && apt-get install -y -qq $$missing >/dev/null; } || exit 1; \
  echo "$@: installed in $$(( $$(date +%s) - t0 )) s"; \
fi
endef

slurm-setup:
	@$(call apt_missing,$(SLURM_PKGS))

slurm-test: slurm-setup $(SETUP_STAMP)
	$(PY) -m pytest -x tests/test_slurm_cluster.py

paraview-setup:
	@$(call apt_missing,$(PARAVIEW_PKGS))

paraview-test: paraview-setup $(SETUP_STAMP)
	$(PY) -m pytest -x tests/test_render_vtk.py

# The benchmarks print their tables; the DEM ones run their cases into .cache/bench (resumable), so the
# committed references under results/bench are never rewritten. dem_threads wants an idle machine.
bench: $(SETUP_STAMP)
	$(PY) -m bench.fracosc_speed
	$(PY) -m bench.fracosc_coverage --rows $(COVERAGE_ROWS) --replicates $(COVERAGE_REPLICATES) --jobs $(JOBS)
	$(PY) -m bench.dem_cases
	$(PY) -m bench.dem_stiffness
	$(PY) -m bench.dem_wall_bridge_every
	$(PY) -m bench.sweep_worker_overhead
	$(PY) -m bench.shear_preshear
	$(YADE) -n -j2 -x bench/dem_speed_accuracy.py --out .cache/bench
	$(PY) -m bench.dem_threads
	$(PY) -m bench.dem_paired --out .cache/bench/dem_paired.md
	$(PY) -m bench.fracosc_coverage --trade --log bench/fracosc_coverage_log.jsonl

clean-figures:
	rm -f figures/*.png figures/*.pdf results/fits.json results/report.md
