# pipelines/table3.mk - the paper's Table 3 (Mip-NeRF 360 at 12/24 views) as one file target
# per run: scene x views x method x seed (pipelines/runs.mk: the stages, methods, schedules).
# A Mip-NeRF 360 scene is a folder under DATA/mip360 with sparse/0 and images/ (images_4/,
# images_8/ are used when present); the test/train rule is LLFF's. Without any such scene,
# the real COLMAP capture DATA/colmap/beer (71 frames, SIMPLE_RADIAL, undistorted by
# colmap-import) stands in as a 360-style scene.
#
#   make table3 [DATA=..] [VIEWS="12 24"] [METHODS="3dgs nexusgs tasgs"] [SEEDS=0]
#               [SCHEDULE=full|short|10k|paper] [RUNS=/var/tmp/tasgs-runs] [-j N] [LAUNCH=...]
include pipelines/runs.mk
RUNS ?= runs
OUT ?= $(RUNS)/table3$(SCHED_SUFFIX)
# the paper schedule's records apart (results/table3-paper)
RES ?= results/table3$(if $(filter paper,$(SCHEDULE)),-paper)
VIEWS ?= 12 24
METHODS ?= 3dgs nexusgs tasgs
# Mip-NeRF 360 at 1/8 of its original resolution (the sparse-view literature's protocol):
# DATA/mip360/bonsai holds frames at 1/4 already (798x531), so it is read at 1/2; beer's
# 720x1280 frames at 1/4 (180x320)
DOWNSAMPLE ?= 8
DOWNSAMPLE_bonsai ?= 2
DOWNSAMPLE_beer ?= 4
MIP360 := $(sort $(notdir $(patsubst %/sparse/0/,%,$(dir $(wildcard $(DATA)/mip360/*/sparse/0/.)))))
SCENES ?= $(if $(MIP360),$(MIP360),$(if $(wildcard $(DATA)/colmap/beer/sparse/0),beer))
# the folder and size of a scene: under mip360/, or beer under colmap/
mip360_source = --colmap $(if $(filter $(1),$(MIP360)),$(DATA)/mip360/$(1),$(DATA)/colmap/$(1))
downsample = $(or $(DOWNSAMPLE_$(1)),$(DOWNSAMPLE))
$(if $(SCENES),,$(warning no scene with sparse/0 under $(DATA)/mip360, and no $(DATA)/colmap/beer: the table will be empty))
RUNS_table3 :=
$(call table_runs,table3,$(SCENES),$(VIEWS),$(METHODS),mip360_source,downsample)
$(eval $(call table_targets,table3))
