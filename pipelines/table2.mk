# pipelines/table2.mk - the paper's Table 2 (LLFF at 3/6/9 views) as one file target per run:
# scene x views x method x seed (pipelines/runs.mk: the stages, methods and schedules). The
# scenes are the benchmark-format ones of DATA/llff (at 1/8) and the COLMAP-layout ones of
# DATA/llff-colmap (at 1/2, about the same 500x375); the latter are comparable between our
# methods only.
#
#   make table2 [DATA=..] [VIEWS="3 6 9"] [METHODS="3dgs nexusgs tasgs"] [SEEDS=0]
#               [SCHEDULE=full|short|10k|paper] [RUNS=/var/tmp/tasgs-runs] [-j N]
#   make LAUNCH='srun -c2 --mem=8G' table2      every stage as a Slurm job
include pipelines/runs.mk
RUNS ?= runs
OUT ?= $(RUNS)/table2$(SCHED_SUFFIX)
# the paper schedule's records apart (results/table2-paper)
RES ?= results/table2$(if $(filter paper,$(SCHEDULE)),-paper)
VIEWS ?= 3 6 9
METHODS ?= 3dgs nexusgs tasgs
DOWNSAMPLE ?= 8
SCENES ?= $(LLFF_SCENES) $(LLFF_COLMAP_SCENES)
$(if $(SCENES),,$(warning no LLFF scene (a folder with poses_bounds.npy) under $(DATA)/llff: the table will be empty))
RUNS_table2 :=
$(call table_runs,table2,$(SCENES),$(VIEWS),$(METHODS),any_llff_source,any_llff_downsample)
$(eval $(call table_targets,table2))
