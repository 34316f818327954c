# pipelines/runs.mk - one run of the reproduction pipelines as file targets, included by
# table2.mk (LLFF), table3.mk (Mip-NeRF 360) and ablation.mk. A run is
#   colmap-import -> (seg-labels) -> train -> eval-metrics -> export-ply -> run.json
# in OUT/<scene>_<views>v_<method>_s<seed>/. Each stage is a file target written atomically
# by its tool (pipelines/stage.sh records the command line, git describe, wall time and peak
# memory in commands.txt and stages.jsonl), so re-running make after a crash redoes only the
# unfinished stages; an interrupted train resumes from its last --save-every checkpoint, and
# only with the train binary it started with (train.binary holds its hash; another binary
# starts the run again; a run folder from before train.binary existed keeps its partial).
#
# Methods (the ablation's rows are the last five, each one prior more than the one before):
#   3dgs     plain 3DGS: --init colmap (COLMAP on the training views, known poses)
#   3dgs-30k graphdeco's 3DGS defaults at 30k iterations (the second 3DGS row at SCHEDULE=paper)
#   nexusgs  the NexusGS base: --init flow (200k points), --preset nexusgs
#   opacity  + the opacity entropy loss (lambda 0.01)
#   topo     + the topology cycle
#   gnn      + the appearance GNN
#   tasgs    + the SRB loss = TAS-GS (labels from seg-labels: ENet when MODELS has it,
#            else the model-free method)
# Extra rows (the quality issue), each one prior-free regularizer on top of nexusgs:
#   nexusgs-dropout  DropGaussian: training renders drop Gaussians at a rate ramped to 0.1
#                    over the run, the others' opacity x 1/(1 - rate)
#   nexusgs-decay    Binocular3DGS: opacities x 0.995 after every step while densifying,
#                    instead of NexusGS's opacity resets
#   nexusgs-decay-dropout  both of the above
#   nexusgs-mv1      the flow init's depths kept only where another training view agrees
#                    (colmap-import --flow-consist 1: COLMAP's fusion rule) and fused
#   nexusgs-depth    a depth loss against the init's points (train --lambda-depth 0.1: the
#                    rendered expected depth's relative error, alpha-weighted, where a point lands)
#   nexusgs-decay-dropout-depth  decay, dropout and the depth loss
#   nexusgs-warp     Binocular3DGS's warp loss: each step also renders a camera shifted along
#                    the training camera's x axis (up to 5 px of disparity at the median
#                    depth) and warps it back with the rendered depth (train --lambda-warp 1)
#   nexusgs-decay-dropout-warp   decay, dropout and the warp loss
#   <method>-b<N>k   <method> held to a budget of N thousand Gaussians (train --budget)
#   <method>-c<K>k   <method> with its first K thousand iterations at half size (train
#                    --coarse-until: coarse-to-fine, box-filtered targets)
#   nexusgs-noreset  the base with its opacity resets off (best's decay replaces them)
#   nexusgs-p20      the base with best's dropout (ramped to 0.2), its resets kept
#   nexusgs-d<D>-p<P>  decay 0.<D> and dropout 0.<P>: the grid the best row's strengths come from
#   nexusgs-decay-dropout-sh<D>  the best row with SH up to degree D (0 or 1) instead of 3
# A row that makes an inert prior act (the paper-tables issue's diagnosis):
#   tasgs-graphlab   SRB with the model-free graph labels (seg-labels --method graph: regions
#                    of this scene) instead of ENet's Cityscapes classes
#   tasgs-decay-dropout  TAS-GS's priors (opacity entropy, topology, GNN, SRB) on top of the
#                    prior-free pair (opacity decay, DropGaussian): whether the priors add
#                    to the best row, and a TAS-GS whose Gaussian count the decay decides
#   dd-opacity, dd-topo, dd-gnn  the ablation's middle rows (+ L_opacity, + topology,
#                    + GNN) on the same decay and dropout: which prior carries what
#                    tasgs-decay-dropout adds
#   best             the best configuration chosen so far on the validation frames
#                    (results/quality/README.md): nexusgs-d995-p20 (decay and a dropout
#                    rate ramped to 0.2), 10k iterations at SCHEDULE=paper too (its
#                    count was chosen there)
#   best-dv          best with the decay taking only the Gaussians each step's view
#                    projects (train --decay-visible 1): a Gaussian that one training view
#                    of three sees decays a third as often, as often as that view trains it
#   best-du<K>k      best with the decay only in its first K thousand iterations (train
#                    --decay-until; densification goes on to the end): whether what the
#                    decay pruned grows back
#   best-dh<K>k      best with densification only in its first K thousand iterations
#                    (train --densify-until; the decay and dropout go on to the end): the
#                    last ones refine what is there instead of adding Gaussians that do
#                    not converge
#   best-i<N>k       best from an init of N thousand flow points instead of 200k
#   best-nd<W>       best with the needle regularizer at weight W (train --lambda-needle:
#                    a Gaussian's longest axis over 10 times its middle one pays)
#   best-ry<W>       best with the ray-extent regularizer at weight W (train --lambda-ray:
#                    a Gaussian in the step's view whose extent along the ray is over twice
#                    its mean extent across it pays)
#   best-co          best with a second model trained beside it (train --lambda-co: each
#                    step, both render a camera between two training views, and each fits
#                    the other's render; CoR-GS's pseudo-view co-regularization, prior-free)
#   best-co-s<S>     best-co with the pseudo views at a training view moved in its image
#                    plane by up to S/10 scene extents (train --co-spread), beyond the cameras
#   best-iall        best from every flow point (no seeded thinning: the same init for
#                    every seed)
#   best-sfm         best from 3dgs's init (COLMAP's points triangulated from the training
#                    views) instead of the flow init: what the flow init is worth under
#                    best's decay and dropout
#   best-mv<W>       best with the multi-view photometric loss at weight 0.<W> (train
#                    --lambda-mv: each training pixel at its rendered depth against the
#                    colour the other training views see there)
#   best-sp<W>       best with the depth spread regularizer at weight W/100 (train
#                    --lambda-spread: the blended Gaussians' depths along each training
#                    ray pay their squared coefficient of variation, so a ray's colour
#                    comes from one depth layer, not from several that agree only in the
#                    training views)
#   best-lp<N>       best with the position learning rate (start and end) at N% of 3DGS's
#                    (train --lr-pos-init, --lr-pos-final): the flow init's points move
#                    less (or more) before the schedule ends
#   best-shi<N>      best with the SH degree raised every N iterations (train --sh-interval)
#                    instead of NexusGS's 500: view-dependent colour comes later, after the
#                    geometry has settled
#   best-it<K>k      best trained K thousand iterations instead of 10
#   best-ls<N>       best with the scale learning rate 0.<N> (train --lr-scaling) instead of
#                    NexusGS's 0.03: 3DGS, DropGaussian and Binocular3DGS use 0.005
#   best-dg<N>       best with the densification threshold N x 1e-4 (train --densify-grad)
#                    instead of NexusGS's 0.0005: 3DGS's 0.0002 grows more Gaussians for the
#                    decay to choose from, 0.001 fewer
# Every run also scores its validation frames (neither test nor training views):
# val_metrics.json; choices are made there, never on the test views.
# Schedules: SCHEDULE=full (3DGS 10k iterations, the NexusGS family 5000, topology every
# 1000 from 2000), SCHEDULE=10k (both 10k), SCHEDULE=paper (the paper's own, below) or
# SCHEDULE=short (3000 / 1500, topology every 500 from 1000) for a 2-core machine. Either way the GNN refines in the last 1% of the iterations and the SRB
# loss starts at 2/3 (train's defaults). Every variable below can be overridden.
DATA ?= $(if $(wildcard ../shared/data),../shared/data,data)
MODELS ?= $(if $(wildcard ../shared/models),../shared/models,models)
BIN ?= bin
SEEDS ?= 0
THREADS ?= 2
# a train saves its partial checkpoint every SAVE_EVERY iterations (what a killed run loses at most)
SAVE_EVERY ?= 500
LAUNCH ?=
SCHEDULE ?= full
ifeq ($(SCHEDULE),short)
ITERS_3DGS ?= 3000
ITERS_NEXUS ?= 1500
TOPO_SCHED ?= --topo-every 500 --topo-from 1000
else ifeq ($(SCHEDULE),full)
ITERS_3DGS ?= 10000
ITERS_NEXUS ?= 5000
TOPO_SCHED ?= --topo-every 1000 --topo-from 2000
else ifeq ($(SCHEDULE),10k)
ITERS_3DGS ?= 10000
ITERS_NEXUS ?= 10000
TOPO_SCHED ?= --topo-every 1000 --topo-from 2000
else ifeq ($(SCHEDULE),paper)
# the paper's Table 4 and its appendix A.1: 30k iterations, NexusGS's schedule uncompressed
# (--preset nexusgs: densify to 30k, position lr over 30k, resets at 2001 + 3000k to 0.05,
# scaling lr 0.03); topology every 1k after a 2k warm-up with B = 5000 bridging Gaussians,
# S_min 100 and a 1k grace; SRB from 20k (w_base 0.2, w_rare = w_edge = 1); the GNN
# (ratio 0.25, k = 8) from 29.7k. Where the paper is silent: 3 refinements, every 100
# iterations in the last 300 (T_build), of 25 Adam steps per batch (the cost a refinement
# of ~50k-node batches allows inside 15% of the run). The 3DGS row is FSGS's 3DGS setting at
# 10k, where the paper's 3DGS number comes from; 3dgs-30k is graphdeco's defaults at 30k.
ITERS_3DGS ?= 10000
ITERS_NEXUS ?= 30000
TOPO_SCHED ?= --topo-every 1000 --topo-from 2000 --topo-bridge-n 5000 --topo-smin 100 --topo-grace 1000
SRB_FLAGS ?= --lambda-sem 1 --sem-from 20000 --sem-w-base 0.2 --sem-w-rare 1 --sem-w-edge 1
GNN_FLAGS ?= --gnn-every 100 --gnn-from 29700 --gnn-steps 25 --gnn-ratio 0.25 --gnn-k 8
TRAIN_3dgs ?= --lr-pos-steps 10000 --densify-until 10000 --densify-grad 0.0005 --prune-screen 0
else
$(error SCHEDULE must be full, 10k, paper or short, not '$(SCHEDULE)')
endif
ITERS_3dgs-30k ?= 30000
IMPORT_3dgs-30k ?= --init colmap
TRAIN_3dgs-30k ?=

ITERS_3dgs ?= $(ITERS_3DGS)
ITERS_nexusgs ?= $(ITERS_NEXUS)
ITERS_opacity ?= $(ITERS_NEXUS)
ITERS_topo ?= $(ITERS_NEXUS)
ITERS_gnn ?= $(ITERS_NEXUS)
ITERS_tasgs ?= $(ITERS_NEXUS)
IMPORT_3dgs ?= --init colmap
IMPORT_nexusgs ?= --init flow --init-points 200000
IMPORT_opacity ?= $(IMPORT_nexusgs)
IMPORT_topo ?= $(IMPORT_nexusgs)
IMPORT_gnn ?= $(IMPORT_nexusgs)
IMPORT_tasgs ?= $(IMPORT_nexusgs)
ITERS_nexusgs-dropout ?= $(ITERS_NEXUS)
# best's iteration count was chosen on the validation frames (fern, flower: 10k above 30k),
# so at the paper's schedule it trains 10k iterations, its schedule compressed into them
ITERS_best ?= $(if $(filter paper,$(SCHEDULE)),10000,$(ITERS_NEXUS))
IMPORT_best ?= $(IMPORT_nexusgs)
ITERS_nexusgs-decay ?= $(ITERS_NEXUS)
IMPORT_nexusgs-dropout ?= $(IMPORT_nexusgs)
IMPORT_nexusgs-decay ?= $(IMPORT_nexusgs)
ITERS_nexusgs-decay-dropout ?= $(ITERS_NEXUS)
IMPORT_nexusgs-decay-dropout ?= $(IMPORT_nexusgs)
ITERS_nexusgs-mv1 ?= $(ITERS_NEXUS)
IMPORT_nexusgs-mv1 ?= $(IMPORT_nexusgs) --flow-consist 1
OPACITY_FLAGS ?= --lambda-opacity 0.01
GNN_FLAGS ?= --gnn-every 100 --gnn-steps 25
SRB_FLAGS ?= --lambda-sem 1
TRAIN_3dgs ?=
TRAIN_nexusgs ?= --preset nexusgs
TRAIN_opacity ?= $(TRAIN_nexusgs) $(OPACITY_FLAGS)
TRAIN_topo ?= $(TRAIN_opacity) $(TOPO_SCHED)
TRAIN_gnn ?= $(TRAIN_topo) $(GNN_FLAGS)
TRAIN_tasgs ?= $(TRAIN_gnn) $(SRB_FLAGS)
TRAIN_nexusgs-dropout ?= $(TRAIN_nexusgs) --dropout 0.1 --dropout-steps $(ITERS_NEXUS)
TRAIN_best ?= $(TRAIN_nexusgs) $(DECAY_FLAGS) --dropout 0.2 --dropout-steps $(ITERS_best)
DECAY_FLAGS ?= --opacity-decay 0.995 --opacity-reset 100000000 --opacity-reset-first 100000000
DECAY_DROPOUT_FLAGS ?= $(DECAY_FLAGS) --dropout 0.1 --dropout-steps $(ITERS_NEXUS)
TRAIN_nexusgs-decay ?= $(TRAIN_nexusgs) $(DECAY_FLAGS)
TRAIN_nexusgs-decay-dropout ?= $(TRAIN_nexusgs) $(DECAY_DROPOUT_FLAGS)
TRAIN_nexusgs-mv1 ?= $(TRAIN_nexusgs)
DEPTH_FLAGS ?= --lambda-depth 0.1
ITERS_nexusgs-depth ?= $(ITERS_NEXUS)
IMPORT_nexusgs-depth ?= $(IMPORT_nexusgs)
TRAIN_nexusgs-depth ?= $(TRAIN_nexusgs) $(DEPTH_FLAGS)
ITERS_nexusgs-decay-dropout-depth ?= $(ITERS_NEXUS)
IMPORT_nexusgs-decay-dropout-depth ?= $(IMPORT_nexusgs)
TRAIN_nexusgs-decay-dropout-depth ?= $(TRAIN_nexusgs-decay-dropout) $(DEPTH_FLAGS)
WARP_FLAGS ?= --lambda-warp 1 --warp-disp 5
ITERS_nexusgs-warp ?= $(ITERS_NEXUS)
IMPORT_nexusgs-warp ?= $(IMPORT_nexusgs)
TRAIN_nexusgs-warp ?= $(TRAIN_nexusgs) $(WARP_FLAGS)
ITERS_nexusgs-decay-dropout-warp ?= $(ITERS_NEXUS)
IMPORT_nexusgs-decay-dropout-warp ?= $(IMPORT_nexusgs)
TRAIN_nexusgs-decay-dropout-warp ?= $(TRAIN_nexusgs-decay-dropout) $(WARP_FLAGS)
ITERS_tasgs-decay-dropout ?= $(ITERS_NEXUS)
IMPORT_tasgs-decay-dropout ?= $(IMPORT_nexusgs)
TRAIN_tasgs-decay-dropout ?= $(TRAIN_tasgs) $(DECAY_DROPOUT_FLAGS)
SEG_tasgs-decay-dropout ?= $(SEG_tasgs)
# the ablation's middle rows on the same decay and dropout: dd-opacity (+ the opacity
# entropy), dd-topo (+ topology), dd-gnn (+ the GNN); tasgs-decay-dropout adds SRB
define dd_row
ITERS_dd-$(1) ?= $$(ITERS_NEXUS)
IMPORT_dd-$(1) ?= $$(IMPORT_nexusgs)
TRAIN_dd-$(1) ?= $$(TRAIN_$(1)) $$(DECAY_DROPOUT_FLAGS)
endef
$(foreach m,opacity topo gnn,$(eval $(call dd_row,$(m))))
# tasgs-best: TAS-GS's priors on best's decay and dropout, trained best's 10k iterations at
# every SCHEDULE with the priors' timings of the 10k schedule (topology every 1000 from 2000;
# SRB and the GNN at train's defaults, which follow the iteration count)
ITERS_tasgs-best ?= $(ITERS_best)
IMPORT_tasgs-best ?= $(IMPORT_best)
TRAIN_tasgs-best ?= $(TRAIN_best) --lambda-opacity 0.01 --topo-every 1000 --topo-from 2000 --gnn-every 100 --gnn-steps 25 --lambda-sem 1
SEG_tasgs-best ?= $(SEG_tasgs)
ITERS_tasgs-graphlab ?= $(ITERS_NEXUS)
IMPORT_tasgs-graphlab ?= $(IMPORT_nexusgs)
TRAIN_tasgs-graphlab ?= $(TRAIN_tasgs)
SEG_tasgs-graphlab ?= --method graph
ENET := $(MODELS)/enet-cityscapes/enet-cityscapes-cpu.net
SEG_tasgs ?= $(if $(wildcard $(ENET)),--model $(ENET),--method graph)
# every run's test views are also scored at their label boundaries (eval-metrics --labels:
# boundary PSNR, where the SRB loss acts), with the labels TAS-GS trains with
EVAL_SEG ?= $(SEG_tasgs)
# budget rows (the compact/fast issue): <method>-b<N>k is <method> with --budget N000, for
# every method of BUDGET_BASES and N of BUDGETS (nexusgs-b50k: the NexusGS base held to 50k
# Gaussians by significance)
BUDGET_BASES ?= nexusgs nexusgs-dropout tasgs best
BUDGETS ?= 25 50 100 200
define budget_row
ITERS_$(1)-b$(2)k ?= $$(ITERS_$(1))
IMPORT_$(1)-b$(2)k ?= $$(IMPORT_$(1))
TRAIN_$(1)-b$(2)k ?= $$(TRAIN_$(1)) --budget $(2)000
SEG_$(1)-b$(2)k ?= $$(SEG_$(1))
endef
$(foreach m,$(BUDGET_BASES),$(foreach b,$(BUDGETS),$(eval $(call budget_row,$(m),$(b)))))
# the best row's two strengths, chosen on the validation frames: nexusgs-d<D>-p<P> is
# nexusgs with opacity x 0.<D> per step (decay, as nexusgs-decay) and a dropout rate
# ramped to 0.<P> (nexusgs-decay-dropout is d995-p10)
DECAY_GRID ?= 990 995 998
DROPOUT_GRID ?= 05 10 20 30
define decay_dropout_row
ITERS_nexusgs-d$(1)-p$(2) ?= $$(ITERS_NEXUS)
IMPORT_nexusgs-d$(1)-p$(2) ?= $$(IMPORT_nexusgs)
TRAIN_nexusgs-d$(1)-p$(2) ?= $$(TRAIN_nexusgs) $$(subst 0.995,0.$(1),$$(DECAY_FLAGS)) --dropout 0.$(2) --dropout-steps $$(ITERS_NEXUS)
endef
$(foreach d,$(DECAY_GRID),$(foreach p,$(DROPOUT_GRID),$(eval $(call decay_dropout_row,$(d),$(p)))))
# the best row on another init: best-<V> for V of BEST_INITS, whose colmap-import options
# INIT_<V> are pipelines/init_variants.txt's (the list pipelines/flowinit.sh compares untrained)
BEST_INITS ?= rlof deepflow sgbm sgbm-nospeckle sweep-mv1 fill fillfar near1 pnear
INIT_VARIANTS := $(dir $(lastword $(MAKEFILE_LIST)))init_variants.txt
$(foreach v,$(BEST_INITS),$(eval INIT_$(v) ?= $(shell sed -n 's/^$(v) //p' $(INIT_VARIANTS))))
define best_init_row
ITERS_best-$(1) ?= $$(ITERS_best)
IMPORT_best-$(1) ?= $$(IMPORT_best) $$(INIT_$(1))
TRAIN_best-$(1) ?= $$(TRAIN_best)
endef
$(foreach v,$(BEST_INITS),$(eval $(call best_init_row,$(v))))
# best_row(name, flags): a row that is best with flags added to its train command
define best_row
ITERS_$(1) ?= $$(ITERS_best)
IMPORT_$(1) ?= $$(IMPORT_best)
TRAIN_$(1) ?= $$(TRAIN_best) $(2)
endef
$(eval $(call best_row,best-dv,--decay-visible 1))
DECAY_UNTIL ?= 2 5
$(foreach k,$(DECAY_UNTIL),$(eval $(call best_row,best-du$(k)k,--decay-until $(k)000)))
DENSIFY_HALT ?= 5
$(foreach k,$(DENSIFY_HALT),$(eval $(call best_row,best-dh$(k)k,--densify-until $(k)000 --decay-until $(ITERS_best))))
NEEDLE_GRID ?= 1 10
$(foreach w,$(NEEDLE_GRID),$(eval $(call best_row,best-nd$(w),--lambda-needle $(w))))
# best-rbg: best with the background drawn per step (train --random-bg 1)
$(eval $(call best_row,best-rbg,--random-bg 1))
# best-co: best trained beside a second model (train --lambda-co 1: CoR-GS's pseudo-view
# co-regularization, the pseudo views at half size from iteration 500)
$(eval $(call best_row,best-co,--lambda-co 1))
# best-co-s<S>: best-co with the pseudo views off the training views (train --co-spread S/10:
# a training view moved in its image plane by up to S/10 scene extents), where fern's
# validation frames lie, beyond the three training cameras
CO_SPREAD ?= 25
$(foreach n,$(CO_SPREAD),$(eval $(call best_row,best-co-s$(n),--lambda-co 1 --co-spread $(shell awk 'BEGIN { print $(n) / 10 }'))))
RAY_GRID ?= 1 10
$(foreach w,$(RAY_GRID),$(eval $(call best_row,best-ry$(w),--lambda-ray $(w))))
MV_GRID ?= 05 20 50
$(foreach w,$(MV_GRID),$(eval $(call best_row,best-mv$(w),--lambda-mv 0.$(w))))
SPREAD_GRID ?= 5 20 100
$(foreach w,$(SPREAD_GRID),$(eval $(call best_row,best-sp$(w),--lambda-spread $(shell awk 'BEGIN { print $(w) / 100 }'))))
LSCALE_GRID ?= 005 010 050
$(foreach n,$(LSCALE_GRID),$(eval $(call best_row,best-ls$(n),--lr-scaling 0.$(n))))
DGRAD_GRID ?= 2 3 10
$(foreach n,$(DGRAD_GRID),$(eval $(call best_row,best-dg$(n),--densify-grad $(shell awk 'BEGIN { print $(n) / 10000 }'))))
LPOS_GRID ?= 50 200 300
$(foreach n,$(LPOS_GRID),$(eval $(call best_row,best-lp$(n),--lr-pos-init $(shell awk 'BEGIN { print 1.6e-4 * $(n) / 100 }') --lr-pos-final $(shell awk 'BEGIN { print 1.6e-6 * $(n) / 100 }'))))
SH_INTERVAL ?= 1000 1500
$(foreach n,$(SH_INTERVAL),$(eval $(call best_row,best-shi$(n),--sh-interval $(n))))
# best-it<K>k: best trained K thousand iterations, its schedule (densification, the position
# learning rate, the dropout ramp) compressed into them as at 10k
BEST_ITERS ?= 6 8
define best_iters_row
ITERS_best-it$(1)k ?= $(1)000
IMPORT_best-it$(1)k ?= $$(IMPORT_best)
TRAIN_best-it$(1)k ?= $$(TRAIN_nexusgs) $$(DECAY_FLAGS) --dropout 0.2 --dropout-steps $(1)000
endef
$(foreach k,$(BEST_ITERS),$(eval $(call best_iters_row,$(k))))
# best from other flow inits: N thousand points instead of 200k, or every point (no seeded
# thinning: the same init for every seed)
INIT_POINTS ?= 300
define init_points_row
ITERS_best-i$(1)k ?= $$(ITERS_best)
IMPORT_best-i$(1)k ?= --init flow --init-points $(1)000
TRAIN_best-i$(1)k ?= $$(TRAIN_best)
endef
$(foreach n,$(INIT_POINTS),$(eval $(call init_points_row,$(n))))
ITERS_best-iall ?= $(ITERS_best)
IMPORT_best-iall ?= --init flow
TRAIN_best-iall ?= $(TRAIN_best)
ITERS_best-sfm ?= $(ITERS_best)
IMPORT_best-sfm ?= $(IMPORT_3dgs)
TRAIN_best-sfm ?= $(TRAIN_best)
# the best row's two changes to the base apart, on the base's opacity resets: nexusgs-noreset
# is the base with its resets off and no decay (what best's decay replaces them with), and
# nexusgs-p20 is the base with best's dropout (ramped to 0.2) and its resets kept
ITERS_nexusgs-noreset ?= $(ITERS_NEXUS)
IMPORT_nexusgs-noreset ?= $(IMPORT_nexusgs)
TRAIN_nexusgs-noreset ?= $(TRAIN_nexusgs) --opacity-reset 100000000 --opacity-reset-first 100000000
ITERS_nexusgs-p20 ?= $(ITERS_NEXUS)
IMPORT_nexusgs-p20 ?= $(IMPORT_nexusgs)
TRAIN_nexusgs-p20 ?= $(TRAIN_nexusgs) --dropout 0.2 --dropout-steps $(ITERS_NEXUS)
# coarse-to-fine rows (the compact/fast issue): <method>-c<K>k is <method> with its first K
# thousand iterations at half size (train --coarse-until K000), for every method of
# COARSE_BASES and K of COARSE_UNTIL
COARSE_BASES ?= best tasgs-decay-dropout nexusgs tasgs
COARSE_UNTIL ?= 3 5 7 10 15 20
define coarse_row
ITERS_$(1)-c$(2)k ?= $$(ITERS_$(1))
IMPORT_$(1)-c$(2)k ?= $$(IMPORT_$(1))
TRAIN_$(1)-c$(2)k ?= $$(TRAIN_$(1)) --coarse-until $(2)000
SEG_$(1)-c$(2)k ?= $$(SEG_$(1))
endef
$(foreach m,$(COARSE_BASES),$(foreach k,$(COARSE_UNTIL),$(eval $(call coarse_row,$(m),$(k)))))
# the best row at a lower SH degree (train --sh-degree D; degree 1 keeps 12 of the 48
# colour values per Gaussian): on fern's validation frames degree 1 costs 0.59 dB
ITERS_nexusgs-decay-dropout-sh1 ?= $(ITERS_NEXUS)
IMPORT_nexusgs-decay-dropout-sh1 ?= $(IMPORT_nexusgs)
TRAIN_nexusgs-decay-dropout-sh1 ?= $(TRAIN_nexusgs-decay-dropout) --sh-degree 1
ITERS_nexusgs-decay-dropout-sh0 ?= $(ITERS_NEXUS)
IMPORT_nexusgs-decay-dropout-sh0 ?= $(IMPORT_nexusgs)
TRAIN_nexusgs-decay-dropout-sh0 ?= $(TRAIN_nexusgs-decay-dropout) --sh-degree 0
# exec: make's shell becomes the stage, so a SIGTERM to make (which make passes to its
# children) reaches stage.sh, which stops the tool (train saves) before make exits
STAGE = exec $(LAUNCH) bash pipelines/stage.sh
# the run folders of the short schedule are apart from the full one's (runs/table2-short/...)
SCHED_SUFFIX := $(if $(filter short,$(SCHEDULE)),-short)$(if $(filter 10k,$(SCHEDULE)),-10k)$(if $(filter paper,$(SCHEDULE)),-paper)

.DELETE_ON_ERROR:

# run_template(out, scene, source flags, downsample, views, method, seed, list variable):
# the file targets of one run, appended to the list variable; a run already defined (the
# same directory from two tables) is defined once.
define run_template
R := $(1)/$(2)_$(5)v_$(6)_s$(7)
$(8) += $$(R)/run.json
ifndef DEFINED_$$(R)
DEFINED_$$(R) := 1
$$(R)/scene.bin:
	$$(STAGE) $$(@D) import $$@ -- $(BIN)/colmap-import $(3) --downsample $(4) --views $(5) \
	  $(IMPORT_$(6)) --seed $(7) --threads $(THREADS) --work $$(@D)/work --out $$@
$$(R)/labels/labels.json: $$(R)/scene.bin
	$$(STAGE) $$(@D)/.. seg $$@ -- $(BIN)/seg-labels --scene $$< --out $$(@D) $(or $(SEG_$(6)),$(EVAL_SEG)) --threads $(THREADS)
$$(R)/model.ckpt: $$(R)/scene.bin $(if $(SEG_$(6)),$$(R)/labels/labels.json)
	@h=$$$$(sha256sum $(BIN)/train | cut -c1-16); \
	if [ -f $$@.partial ] && [ -f $$(@D)/train.binary ] && [ "$$$$(cat $$(@D)/train.binary)" != "$$$$h" ]; then \
	  echo "$$(@D): $(BIN)/train is not the binary this run started with: it starts again" >&2; rm -f $$@.partial; fi; \
	echo $$$$h > $$(@D)/train.binary
	$$(STAGE) $$(@D) train $$@.partial -- $(BIN)/train --scene $$< --out $$@.partial --iters $(ITERS_$(6)) --seed $(7) \
	  --threads $(THREADS) --save-every $(SAVE_EVERY) $$$$([ -f $$@.partial ] && echo --resume $$@.partial) \
	  $$$$($(BIN)/train --help | grep -q -- --events && echo --events $$(@D)/events.jsonl) \
	  $(TRAIN_$(6)) $(if $(SEG_$(6)),--labels $$(@D)/labels) --quiet
	mv $$@.partial $$@
$$(R)/metrics.json: $$(R)/model.ckpt $(if $(or $(SEG_$(6)),$(EVAL_SEG)),$$(R)/labels/labels.json)
	$$(STAGE) $$(@D) eval $$@ -- $(BIN)/eval-metrics --scene $$(@D)/scene.bin --ckpt $$< --renders $$(@D)/renders \
	  --sheet $$(@D)/sheet.png $(if $(or $(SEG_$(6)),$(EVAL_SEG)),--labels $$(@D)/labels) --threads $(THREADS) --out $$@
$$(R)/val_metrics.json: $$(R)/model.ckpt
	$$(STAGE) $$(@D) val $$@ -- $(BIN)/eval-metrics --scene $$(@D)/scene.bin --ckpt $$< --split val \
	  --threads $(THREADS) --out $$@
$$(R)/model.ply: $$(R)/model.ckpt
	$$(STAGE) $$(@D) export $$@ -- $(BIN)/export-ply $$< $$@
$$(R)/run.json: $$(R)/metrics.json $$(R)/val_metrics.json $$(R)/model.ply
	/usr/bin/python3 pipelines/run_record.py $$(@D) $(2) $(5) $(6) $(7) $$@
endif
endef

# every scene folder with poses_bounds.npy under DATA/llff (table2.mk, ablation.mk), and the
# LLFF scenes in COLMAP's layout under DATA/llff-colmap (sparse/0 + images/, ~1000x750)
LLFF_SCENES = $(sort $(notdir $(patsubst %/,%,$(dir $(wildcard $(DATA)/llff/*/poses_bounds.npy)))))
LLFF_COLMAP_SCENES = $(sort $(notdir $(patsubst %/sparse/0/,%,$(dir $(wildcard $(DATA)/llff-colmap/*/sparse/0/images.*)))))
llff_source = --llff $(DATA)/llff/$(1)
# either layout by the scene's name: the benchmark format at DOWNSAMPLE (8: 504x378), the
# COLMAP layout at DOWNSAMPLE_COLMAP (2: about 500x375, the same working size)
DOWNSAMPLE_COLMAP ?= 2
any_llff_source = $(if $(filter $(1),$(LLFF_COLMAP_SCENES)),--colmap $(DATA)/llff-colmap/$(1),--llff $(DATA)/llff/$(1))
any_llff_downsample = $(if $(filter $(1),$(LLFF_COLMAP_SCENES)),$(DOWNSAMPLE_COLMAP),$(DOWNSAMPLE))

# table_runs(name, scenes, views, methods, source function, downsample function): the runs
# of a table (scene x views x method x SEEDS, in OUT), their run.json files in RUNS_<name>
table_runs = $(foreach s,$(2),$(foreach v,$(3),$(foreach m,$(4),$(foreach e,$(SEEDS),\
  $(eval $(call run_template,$(OUT),$(s),$(call $(5),$(s)),$(call $(6),$(s)),$(v),$(m),$(e),RUNS_$(1)))))))
# table_targets(name): <name>-runs, and <name>: each run's record (commands and stage times
# included) as RES/runs/<run folder>.json, then RES/table.md and table.csv by tables.py over
# every run record there (<run>_s<seed>.json), so a make of some of the runs keeps the rows
# of the others
define table_targets
.PHONY: $(1) $(1)-runs
$(1)-runs: $$(RUNS_$(1))
$(1): $(1)-runs
	@mkdir -p $$(RES)/runs
	@for f in $$(RUNS_$(1)); do cp $$$$f $$(RES)/runs/$$$$(basename $$$$(dirname $$$$f)).json; done
	/usr/bin/python3 pipelines/tables.py $(1) $$(RES) $$$$(ls $$(RES)/runs/*.json | grep '_s[0-9]*\.json$$$$')
endef
