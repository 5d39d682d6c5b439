# Every artefact of the thesis that pam reproduces, each from its script, rerun only when its
# inputs or the binary changed. `make -j` safe: no two targets write one file, and the
# sweeps' shards are targets of their own.
#
#   make all                  every artefact (hours: the confusion matrices are most of it)
#   make quick                the artefacts of minutes: Table 2.2, Figs. 2.11, 2.12, Table 3.1,
#                             Figs. 3.3, 3.4
#   make table-3-1 fig-3-3    one or more artefacts by name (`make help` lists them)
#   make -j4 SHARDS=4 fig-3-3 a sweep in 4 shards side by side, merged to the same bytes
#   make results/README.md    the results' overview against the thesis, from every result it
#                             summarises (those missing are made: hours); to regenerate it
#                             from the results there are: python3 scripts/results-readme.py
#
# PAM is the binary every script runs (built here by cargo, the target directory from
# CARGO_TARGET_DIR). A sweep (Table 3.1, Fig. 3.3, BO against its design, the confusion
# matrices, Fig. 3.4, Table 4.2) runs as SHARDS parts (default 1) that `pam merge` combines; on a Slurm
# cluster use scripts/slurm-sweep.sh SCRIPT N instead (README.md, "Reproducing the thesis").

TARGET_DIR ?= $(or $(CARGO_TARGET_DIR),target)
PAM ?= $(TARGET_DIR)/release/pam
SIM2 ?= $(TARGET_DIR)/release/pam-sim2
SHARDS ?= 1
SWEEP := $(wildcard scripts/lib/*.sh)
export PAM

.PHONY: all quick help FORCE table-2-2 fig-2-11 fig-2-12 table-3-1 fig-3-3 fig-3-4 \
	bo-vs-design confusion table-4-2 fig-4-3 fig-4-6 fig-4-7

# cargo decides whether the binaries changed: a target that depends on them reruns only when
# the build wrote a new one.
$(PAM) $(SIM2) &: FORCE
	cargo build --release --quiet --bins
FORCE:

# sweep NAME SCRIPT PARTS-DIR OUTPUTS [ENV] [EXTRA-INPUTS]: shard i of SHARDS is the part
# PARTS-DIR/SHARDS/part-i-of-SHARDS.part; the outputs are the merge of all of them.
define sweep
$(1)_parts := $$(foreach i,$$(shell seq 1 $(SHARDS)),$(3)/$(SHARDS)/part-$$(i)-of-$(SHARDS).part)
$(3)/$(SHARDS)/part-%-of-$(SHARDS).part: $(2) $(SWEEP) $(PAM) $(6)
	$(5) PARTS=$(3)/$(SHARDS) $(2) part $$*/$(SHARDS) > /dev/null
$(4) &: $$($(1)_parts)
	$(5) PARTS=$(3)/$(SHARDS) $(2) merge > /dev/null
endef

P := results/parts

# Table 2.2, Figs. 2.11 and 2.12: Algorithm 1 on the hitting motion, one seed (under 1 min).
TUNE_BO := results/tune-bo/table-2-2.txt results/tune-bo/fig-2-12.svg \
	results/tune-bo/fig-2-11.svg results/tune-bo/pareto.txt results/tune-bo/trials.parquet \
	results/tune-bo/tuned-gains.toml
$(TUNE_BO) &: scripts/tune-bo.sh $(PAM)
	@mkdir -p results/times
	t=$$(date +%s); scripts/tune-bo.sh > /dev/null; echo $$(( $$(date +%s) - t )) > results/times/tune-bo.s
table-2-2 fig-2-11 fig-2-12: $(TUNE_BO)

# Table 3.1 (225 jobs, under 1 min) and Fig. 3.3 (270 jobs, about 10 min of jobs).
$(eval $(call sweep,t31,scripts/table-3-1.sh,$(P)/table-3-1,results/table-3-1.md results/table-3-1-runs.csv))
table-3-1: results/table-3-1.md
$(eval $(call sweep,f33,scripts/fig-3-3.sh,$(P)/fig-3-3,results/fig-3-3/fig-3-3.md results/fig-3-3/fig-3-3.svg results/fig-3-3/runs.csv))
fig-3-3: results/fig-3-3/fig-3-3.md

# Fig. 3.4: VRC against the PIDs, with the BO-tuned gains of Table 2.2 (6 jobs, about 5 min).
$(eval $(call sweep,f34,scripts/fig-3-4.sh,$(P)/fig-3-4,results/fig-3-4/table.md results/fig-3-4/runs.csv,,results/tune-bo/tuned-gains.toml))
fig-3-4: results/fig-3-4/table.md

# BO against its own space-filling design, seeds 1-10 (issue 14, 40 jobs, about 2 min).
$(eval $(call sweep,bvd,scripts/bo-vs-design.sh,$(P)/bo-vs-design,results/bo-vs-design.md results/bo-vs-design-runs.csv))
bo-vs-design: results/bo-vs-design.md

# The diagnosis's confusion matrices (issue 12; hours each on 2 cores), with the settings
# their headers name.
CONF_PERTURBED := SIM=perturbed STRENGTHS=1 SEEDS="1 2" CONTROLS=16 OUT=results/confusion-perturbed.md
CONF_SIM2 := SIM=sim2 OUT=results/confusion-sim2.md
CONF_SIM2_50 := SIM=sim2 RATE=50 EFFECTS="delay hysteresis friction thermal" STRENGTHS=1 SEEDS="1 2" \
	CONTROLS=4 PAIRS= OUT=results/confusion-sim2-50hz.md
$(eval $(call sweep,cp,scripts/confusion.sh,$(P)/confusion-perturbed,results/confusion-perturbed.md results/confusion-perturbed-runs.jsonl,$(CONF_PERTURBED)))
$(eval $(call sweep,cs,scripts/confusion.sh,$(P)/confusion-sim2,results/confusion-sim2.md results/confusion-sim2-runs.jsonl,$(CONF_SIM2),$(SIM2)))
$(eval $(call sweep,cs50,scripts/confusion.sh,$(P)/confusion-sim2-50hz,results/confusion-sim2-50hz.md results/confusion-sim2-50hz-runs.jsonl,$(CONF_SIM2_50),$(SIM2)))
confusion: results/confusion-perturbed.md results/confusion-sim2.md results/confusion-sim2-50hz.md

# Table 4.2, Figs. 4.3, 4.6, 4.7: PPO's return and smash over seeds 1-3 (about 25 min).
$(eval $(call sweep,t42,scripts/table-4-2.sh,$(P)/table-4-2,results/table-4-2/table-4-2.md results/table-4-2/runs.jsonl results/table-4-2/fig-4-6-4-7.svg,,$(wildcard datasets/ball-flights/*.json)))
table-4-2 fig-4-3 fig-4-6 fig-4-7: results/table-4-2/table-4-2.md

SUMMARISED := results/tune-bo/table-2-2.txt results/table-3-1-runs.csv results/fig-3-3/fig-3-3.md \
	results/fig-3-4/table.md results/table-4-2/runs.jsonl results/confusion-sim2.md \
	results/confusion-perturbed.md
results/README.md: scripts/results-readme.py $(SUMMARISED)
	python3 scripts/results-readme.py > /dev/null

quick: table-2-2 table-3-1 fig-3-3 fig-3-4
all: quick bo-vs-design table-4-2 confusion results/README.md

help:
	@echo "artefacts: table-2-2 fig-2-11 fig-2-12 table-3-1 fig-3-3 fig-3-4 bo-vs-design"
	@echo "           table-4-2 fig-4-3 fig-4-6 fig-4-7 confusion; quick; all"
	@echo "SHARDS=N runs each sweep as N parts (make -jN runs them side by side)"
