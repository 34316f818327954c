# pipelines/table2.mk - the paper's Table 2 (LLFF at 3/6/9 views) as one file target per run:
# scene x views x method x seed (pipelines/runs.mk: the stages, methods and schedules).
#
#   make table2 [DATA=..] [VIEWS="3 6 9"] [METHODS="3dgs nexusgs tasgs"] [SEEDS=0]
#               [SCHEDULE=full|short] [-j N]
#   make LAUNCH='srun -c2 --mem=8G' table2      every stage as a Slurm job
include pipelines/runs.mk
OUT ?= runs/table2$(SCHED_SUFFIX)
RES ?= results/table2
VIEWS ?= 3 6 9
METHODS ?= 3dgs nexusgs tasgs
DOWNSAMPLE ?= 8
SCENES ?= $(LLFF_SCENES)
downsample = $(DOWNSAMPLE)
$(if $(SCENES),,$(warning no LLFF scene (a folder with poses_bounds.npy) under $(DATA)/llff: the table will be empty))
RUNS_table2 :=
$(call table_runs,table2,$(SCENES),$(VIEWS),$(METHODS),llff_source,downsample)
$(eval $(call table_targets,table2))
