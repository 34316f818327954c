# pipelines/table2.mk - the paper's Table 2 (LLFF at 3/6/9 views) as one file target per run:
# scene x views x method x seed, each a composition of the tools through files
#   colmap-import -> (seg-labels) -> train -> eval-metrics -> export-ply -> run.json
# in OUT/<scene>_<views>v_<method>_s<seed>/. Each stage is a file target written atomically
# by its tool (pipelines/stage.sh records the command line, git describe, wall time and peak
# memory in commands.txt and stages.jsonl), so re-running make after a crash redoes only the
# unfinished stages; an interrupted train resumes from its last --save-every checkpoint.
#
#   make table2 [DATA=..] [VIEWS="3 6 9"] [METHODS="3dgs nexusgs tasgs"] [SEEDS=0] [-j N]
#   make LAUNCH='srun -c2 --mem=8G' table2      every stage as a Slurm job
#
# Methods (train flags in the variables below, all overridable):
#   3dgs     plain 3DGS: --init colmap (COLMAP on the training views, known poses), 10k its
#   nexusgs  the NexusGS base: --init flow (200k points), --preset nexusgs
#   tasgs    NexusGS base + opacity entropy + topology cycle + appearance GNN + SRB loss
#            (labels from seg-labels: ENet when MODELS has it, else the model-free method)
DATA ?= $(if $(wildcard ../shared/data),../shared/data,data)
MODELS ?= $(if $(wildcard ../shared/models),../shared/models,models)
BIN ?= bin
OUT ?= runs/table2
RES ?= results/table2
VIEWS ?= 3 6 9
METHODS ?= 3dgs nexusgs tasgs
SEEDS ?= 0
THREADS ?= 2
LAUNCH ?=
DOWNSAMPLE ?= 8
# every scene folder with poses_bounds.npy under DATA/llff
SCENES ?= $(sort $(notdir $(patsubst %/,%,$(dir $(wildcard $(DATA)/llff/*/poses_bounds.npy)))))

ITERS_3dgs ?= 10000
ITERS_nexusgs ?= 5000
ITERS_tasgs ?= 5000
IMPORT_3dgs ?= --init colmap
IMPORT_nexusgs ?= --init flow --init-points 200000
IMPORT_tasgs ?= $(IMPORT_nexusgs)
TRAIN_3dgs ?=
TRAIN_nexusgs ?= --preset nexusgs
ENET := $(MODELS)/enet-cityscapes/enet-cityscapes-cpu.net
SEG_tasgs ?= $(if $(wildcard $(ENET)),--model $(ENET),--method graph)
TRAIN_tasgs ?= --preset nexusgs --lambda-opacity 0.01 --topo-every 1000 --topo-from 2000 \
               --gnn-every 100 --gnn-steps 25 --lambda-sem 1
STAGE = $(LAUNCH) bash pipelines/stage.sh

.PHONY: table2 table2-runs
.DELETE_ON_ERROR:

RUNS :=
# run_template(scene, views, method, seed)
define run_template
R := $(OUT)/$(1)_$(2)v_$(3)_s$(4)
RUNS += $$(R)/run.json
$$(R)/scene.bin:
	$$(STAGE) $$(@D) import $$@ -- $(BIN)/colmap-import --llff $(DATA)/llff/$(1) --downsample $(DOWNSAMPLE) --views $(2) \
	  $(IMPORT_$(3)) --seed $(4) --threads $(THREADS) --work $$(@D)/work --out $$@
$$(R)/labels/labels.json: $$(R)/scene.bin
	$$(STAGE) $$(@D)/.. seg $$@ -- $(BIN)/seg-labels --scene $$< --out $$(@D) $(SEG_$(3)) --threads $(THREADS)
$$(R)/model.ckpt: $$(R)/scene.bin $(if $(SEG_$(3)),$$(R)/labels/labels.json)
	$$(STAGE) $$(@D) train $$@.partial -- $(BIN)/train --scene $$< --out $$@.partial --iters $(ITERS_$(3)) --seed $(4) \
	  --threads $(THREADS) --save-every 500 $$$$([ -f $$@.partial ] && echo --resume $$@.partial) \
	  $(TRAIN_$(3)) $(if $(SEG_$(3)),--labels $$(@D)/labels) --quiet
	mv $$@.partial $$@
$$(R)/metrics.json: $$(R)/model.ckpt
	$$(STAGE) $$(@D) eval $$@ -- $(BIN)/eval-metrics --scene $$(@D)/scene.bin --ckpt $$< --renders $$(@D)/renders \
	  --sheet $$(@D)/sheet.png --threads $(THREADS) --out $$@
$$(R)/model.ply: $$(R)/model.ckpt
	$$(STAGE) $$(@D) export $$@ -- $(BIN)/export-ply $$< $$@
$$(R)/run.json: $$(R)/metrics.json $$(R)/model.ply
	/usr/bin/python3 pipelines/run_record.py $$(@D) $(1) $(2) $(3) $(4) $$@
endef
$(foreach s,$(SCENES),$(foreach v,$(VIEWS),$(foreach m,$(METHODS),$(foreach e,$(SEEDS),\
  $(eval $(call run_template,$(s),$(v),$(m),$(e)))))))

table2-runs: $(RUNS)
table2: table2-runs
	@mkdir -p $(RES)
	/usr/bin/python3 pipelines/table2.py $(RES) $(RUNS)
