# pipelines/ablation.mk - the paper's ablation table: LLFF at 3 views, five rows, each one
# prior more than the row above (pipelines/runs.mk: methods and schedules):
#   nexusgs   NexusGS base (flow init, --preset nexusgs)
#   opacity   + opacity entropy loss
#   topo      + topology cycle
#   gnn       + appearance GNN
#   tasgs     + SRB loss = TAS-GS
# The runs live in the same folder as Table 2's (OUT=$(RUNS)/table2<schedule>), so the NexusGS-base and
# TAS-GS runs of one are the other's, made once.
#
#   make ablation [DATA=..] [SCHEDULE=full|short] [SEEDS=0] [-j N] [LAUNCH=...]
include pipelines/runs.mk
RUNS ?= runs
OUT ?= $(RUNS)/table2$(SCHED_SUFFIX)
RES ?= results/ablation$(if $(filter paper,$(SCHEDULE)),-paper)
VIEWS ?= 3
ROWS ?= nexusgs opacity topo gnn tasgs
DOWNSAMPLE ?= 8
SCENES ?= $(LLFF_SCENES)
downsample = $(DOWNSAMPLE)
$(if $(SCENES),,$(warning no LLFF scene (a folder with poses_bounds.npy) under $(DATA)/llff: the table will be empty))
RUNS_ablation :=
$(call table_runs,ablation,$(SCENES),$(VIEWS),$(ROWS),llff_source,downsample)
$(eval $(call table_targets,ablation))
