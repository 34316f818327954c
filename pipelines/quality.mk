# pipelines/quality.mk - the base-quality rows (issue: a base that reaches the learned-prior
# methods): the NexusGS base and each prior-free regularizer on top of it (runs.mk's
# methods), on the LLFF scenes at 3 views (the benchmark format of DATA/llff at 1/8 and the
# COLMAP layout of DATA/llff-colmap at 1/2, both about 500x375), as one file target per run.
#
#   make quality [RUNS=/var/tmp/tasgs-runs] [SCHEDULE=10k] [METHODS=...] [SCENES=...] [SEEDS=0] [-j2 THREADS=1]
#
# Every run scores its test views (metrics.json) and its validation frames (val_metrics.json,
# neither test nor training views): a choice between rows is made on val PSNR.
SCHEDULE ?= 10k
include pipelines/runs.mk
RUNS ?= runs
OUT ?= $(RUNS)/quality$(SCHED_SUFFIX)
RES ?= results/quality
VIEWS ?= 3
METHODS ?= nexusgs nexusgs-dropout nexusgs-decay
DOWNSAMPLE ?= 8
SCENES ?= $(LLFF_SCENES) $(LLFF_COLMAP_SCENES)
RUNS_quality :=
$(call table_runs,quality,$(SCENES),$(VIEWS),$(METHODS),any_llff_source,any_llff_downsample)
$(eval $(call table_targets,quality))
