# TAS-GS on the CPU: a pipeline of small tools over one library (see README.md).
#   make            build bin/* (portable x86-64-v3; NATIVE=1 for -march=native)
#   make demo       install deps, build, run the embedded synthetic scene end to end
#   make test       install deps, build, run the test suite
#   make bench      rasterizer/trainer benchmark -> results/bench/
#   make photos PHOTOS=DIR  a folder of photos (DIR/images/) -> COLMAP on the CPU -> a scored model
#   make table2 / table3 / ablation   the paper's tables as one make target per run (pipelines/*.mk)
#   make flowinit       the flow-init variants scored before training (results/flowinit; VARIANTS=...)
#   make gnn-control    the appearance GNN on a scene whose far side only test cameras see
SHELL := /bin/bash
CC ?= gcc
CXX ?= g++
ARCH := $(if $(NATIVE),-march=native,-march=x86-64-v3)
OPT ?= -O3
CFLAGS ?= $(OPT) $(ARCH) -g
# SAN: extra compile and link flags (sanitizers: make test-asan, make fuzz); SAN_C: C only
SAN ?=
SAN_C ?=
# lib/ in layers, each a folder that includes only its own and lower ones (tests/layers.sh):
# core < render < io < optim < priors < vision < train
LIB_LAYERS := core render io optim priors vision train
LIB_INC := $(LIB_LAYERS:%=-Ilib/%)
CFLAGS += $(SAN) $(SAN_C) -std=gnu11 -fopenmp -fno-math-errno -Wall -Wextra -Wno-unused-parameter -Wno-format-truncation -I/usr/include/OpenEXR $(LIB_INC)
CXXFLAGS ?= $(OPT) $(ARCH) -g
CXXFLAGS += $(SAN) -std=c++17 -fopenmp -Wall $(LIB_INC) -I/usr/include/opencv4
LDLIBS := -lopencv_dnn -lopencv_optflow -lopencv_ximgproc -lopencv_video -lopencv_calib3d -lopencv_imgproc -lopencv_core -lOpenImageIO -lOpenImageIO_Util -lOpenEXRCore-3_1 -lflann -ljpeg -lstdc++ -lm -fopenmp
BUILD ?= build
BIN ?= bin

# data: ../shared when present (a user's machine may not have it)
DATA ?= $(if $(wildcard ../shared/data),../shared/data,data)
MODELS ?= $(if $(wildcard ../shared/models),../shared/models,models)
THREADS ?= 2

LIB_C := $(wildcard $(LIB_LAYERS:%=lib/%/*.c))
LIB_CXX := $(wildcard $(LIB_LAYERS:%=lib/%/*.cpp))
LIB_H := $(wildcard $(LIB_LAYERS:%=lib/%/*.h))
# the blend forward and backward again for x86-64-v4 (16-lane AVX-512), which
# lib/render/render_blend.c calls on a CPU that has it
BLEND_V4 := $(BUILD)/lib/render/render_blend_fwd_v4.o $(BUILD)/lib/render/render_blend_bwd_v4.o
LIB_OBJ := $(LIB_C:lib/%.c=$(BUILD)/lib/%.o) $(LIB_CXX:lib/%.cpp=$(BUILD)/lib/%.o) $(BLEND_V4)
TOOLS := colmap-import seg-labels train topo-repair gnn-refine eval-metrics export-ply synth-scene
TOOL_BIN := $(TOOLS:%=$(BIN)/%)
# the differentiable pieces, again in double precision for gradient checks
DBL_SRC := lib/core/core.c lib/render/render_project.c lib/render/render_bin.c lib/render/render_blend.c lib/render/render_blend_fwd.c lib/render/render_blend_bwd.c lib/render/render_blend_ref.c lib/optim/loss.c lib/priors/srb.c lib/priors/gnn.c
DBL_OBJ := $(DBL_SRC:lib/%.c=$(BUILD)/dbl/%.o)
FUZZ_TARGETS := colmap_bin colmap_txt npy ply scene ckpt
TEST_BIN := $(BUILD)/tests/hardcases $(BUILD)/tests/imgcmp $(BUILD)/tests/gradcheck $(BUILD)/tests/gnnprop $(BUILD)/tests/semcheck $(BUILD)/tests/gnncheck $(BUILD)/tests/gnn_dump $(BUILD)/tests/flowcheck $(BUILD)/tests/topocheck $(BUILD)/tests/unit $(BUILD)/tests/raster_dump $(BUILD)/tests/lpips_dump $(BUILD)/tests/bench $(BUILD)/tests/bench_topo $(BUILD)/tests/bench_gnn \
  $(FUZZ_TARGETS:%=$(BUILD)/tests/fuzz_%)

.PHONY: all deps photos quality table2 table3 ablation flowinit gnn-control speed-error speed-error-paper paper-status test test-slurm test-bins test-asan test-valgrind test-viewer viewer-deps view figures demo bench bench-ab bench-ir clean
all: $(TOOL_BIN)

# rebuild everything when the flags change (NATIVE=1 vs the portable default)
FLAGS_NOW := $(CC) $(CFLAGS) | $(CXX) $(CXXFLAGS)
$(shell mkdir -p $(BUILD); [ "$$(cat $(BUILD)/flags.txt 2>/dev/null)" = '$(FLAGS_NOW)' ] || echo '$(FLAGS_NOW)' > $(BUILD)/flags.txt)
$(BUILD)/lib/%.o: lib/%.c $(LIB_H) $(BUILD)/flags.txt
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -c $< -o $@
$(BUILD)/lib/render/render_blend.o $(BUILD)/lib/render/render_blend_fwd.o $(BUILD)/lib/render/render_blend_bwd.o: CFLAGS += -DBLEND_DISPATCH
$(BLEND_V4): $(BUILD)/lib/render/%_v4.o: lib/render/%.c $(LIB_H) $(BUILD)/flags.txt
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -march=x86-64-v4 -DBLEND_V4 -c $< -o $@
$(BUILD)/lib/%.o: lib/%.cpp $(LIB_H) $(BUILD)/flags.txt
	@mkdir -p $(@D)
	$(CXX) $(CXXFLAGS) -c $< -o $@
$(BUILD)/dbl/%.o: lib/%.c $(LIB_H) $(BUILD)/flags.txt
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -DTG_DOUBLE -c $< -o $@
$(BUILD)/libtasgs.a: $(LIB_OBJ)
	rm -f $@   # ar adds to an archive: a renamed source's old object would stay in it
	ar rcs $@ $^
$(BIN)/%: cmd/%.c cmd/cli.h $(BUILD)/libtasgs.a
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $< $(BUILD)/libtasgs.a $(LDLIBS) -o $@
$(BUILD)/tests/gradcheck: tests/gradcheck.c $(DBL_OBJ)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -DTG_DOUBLE $^ -lm -fopenmp -o $@
$(BUILD)/tests/gnncheck: tests/gnncheck.c $(DBL_OBJ)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -DTG_DOUBLE $^ -lm -fopenmp -o $@
$(BUILD)/tests/semcheck: tests/semcheck.c $(DBL_OBJ)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -DTG_DOUBLE $^ -lm -fopenmp -o $@
$(BUILD)/tests/raster_dump: tests/raster_dump.c $(BUILD)/libtasgs.a
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $< $(BUILD)/libtasgs.a $(LDLIBS) -o $@
$(BUILD)/tests/%: tests/%.c $(BUILD)/libtasgs.a
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $< $(BUILD)/libtasgs.a $(LDLIBS) -o $@

# Debian 12 packages; installed only when missing (needs root)
PKGS := gcc g++ make libopencv-dev libopenimageio-dev libflann-dev libopenexr-dev libjpeg62-turbo-dev colmap \
        python3-numpy python3-torch python3-torchvision pkg-config
deps:
	@missing=$$(for p in $(PKGS); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then echo "installing:$$missing"; \
	  apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $$missing; fi

test: deps
	$(MAKE) all $(TEST_BIN)
	DATA=$(DATA) MODELS=$(MODELS) THREADS=$(THREADS) bash tests/run.sh "$(T)"

# the same suite with every tool and test program built with ASan+UBSan (gcc; -O1); any
# report fails the run (.ci/run calls it after make test); the GNN propagation test runs 20
# steps instead of 300 and checks only that the error does not grow (-O1 + ASan is ~10x slower)
ASAN_SAN := -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
test-bins: all $(TEST_BIN)
test-asan: deps
	$(MAKE) BUILD=build-asan BIN=bin-asan OPT=-O1 SAN="$(ASAN_SAN)" test-bins
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp:print_suppressions=0 \
	UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 BUILD=build-asan BIN=bin-asan GNNPROP_STEPS=20 GNNPROP_BAR=0 \
	  DATA=$(DATA) MODELS=$(MODELS) THREADS=$(THREADS) bash tests/run.sh "$(T)"

demo: deps
	$(MAKE) all
	THREADS=$(THREADS) bash pipelines/demo.sh

bench: all $(BUILD)/tests/bench $(BUILD)/tests/bench_topo $(BUILD)/tests/bench_gnn
	DATA=$(DATA) bash pipelines/bench.sh
	THREADS=$(THREADS) bash pipelines/bench_topo.sh
	THREADS=$(THREADS) bash pipelines/bench_gnn.sh

# paired A/B of two benchmark binaries on the model make bench uses (its runs/bench/fern9.*
# unless BENCH_SCENE/BENCH_CKPT name one): BASE=old bench binary, results on stdout
BENCH_SCENE ?= runs/bench/fern9.scene
BENCH_CKPT ?= runs/bench/fern9.ckpt
bench-ab: all $(BUILD)/tests/bench
	@test -n "$(BASE)" || { echo "bench-ab: set BASE=path/to/an/older/build/tests/bench"; exit 2; }
	bash pipelines/bench_ab.sh $(BASE) $(BUILD)/tests/bench $(BENCH_SCENE) $(BENCH_CKPT) $(THREADS) $(or $(GAUSSIANS),100000)
# the same two binaries' instructions per stage under cachegrind (exact; about 3 minutes at 100k)
bench-ir: all $(BUILD)/tests/bench
	@test -n "$(BASE)" || { echo "bench-ir: set BASE=path/to/an/older/build/tests/bench"; exit 2; }
	bash pipelines/bench_ir.sh $(BASE) $(BUILD)/tests/bench $(BENCH_SCENE) $(BENCH_CKPT) $(or $(GAUSSIANS),100000)

# contact sheets for every results/llff row whose checkpoint is still in runs/ (the runs of
# the retired llff/ablation-llff scripts, in git history before rev 98894df), linked from
# results/llff/table.md
figures: all
	THREADS=$(THREADS) /usr/bin/python3 pipelines/figures.py results/llff $(BIN)
	/usr/bin/python3 pipelines/table.py results/llff > /dev/null

# ---- the web viewer (issue #9): @mkkellogg/gaussian-splats-3d from npm, Debian chromium
VIEWER := pipelines/viewer
viewer-deps: deps
	@dpkg -s chromium >/dev/null 2>&1 || { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends chromium; }
	@command -v node >/dev/null || { DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends nodejs npm; }
	@[ -d $(VIEWER)/node_modules/@mkkellogg ] || (cd $(VIEWER) && npm ci --no-audit --no-fund)
# our PLY and .splat in the viewer at every test camera vs eval-metrics, with negative controls
test-viewer: viewer-deps
	$(MAKE) all $(BUILD)/tests/imgcmp
	THREADS=$(THREADS) bash tests/viewer.sh
# make view SCENE=x.scene CKPT=x.ckpt [CAM=name|index] [PORT=8080]: the model in the viewer
# on 127.0.0.1, opening at the first test camera (or CAM), orbit controls from there
PORT ?= 8080
view: viewer-deps all
	@[ -n "$(SCENE)" ] && [ -n "$(CKPT)" ] || { echo "usage: make view SCENE=x.scene CKPT=x.ckpt [CAM=..] [PORT=8080]"; exit 2; }
	@mkdir -p runs/view
	@$(BIN)/export-ply "$(CKPT)" runs/view/model.ply > /dev/null
	@$(BIN)/export-ply --cameras "$(SCENE)" runs/view/cameras.json > /dev/null
	@echo "open http://127.0.0.1:$(PORT)/?model=/data/model.ply&cameras=/data/cameras.json$(if $(CAM),&cam=$(CAM))  (Ctrl-C stops)"
	node $(VIEWER)/serve.mjs runs/view $(PORT)

# PSNR against time, iterations and Gaussians for 3DGS and TAS-GS, fern 3 views -> results/speed-error/
speed-error: all
	@dpkg -s gnuplot-nox >/dev/null 2>&1 || DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends gnuplot-nox
	DATA=$(DATA) MODELS=$(MODELS) BIN=$(BIN) bash pipelines/speed_error.sh

# the same at the paper's schedule, from the fern run records of the tables (PSNR against
# core-hours and Gaussians; SPEED_RECORDS to choose them) -> results/speed-error/paper_*
SPEED_RECORDS ?= $(filter-out %.train.json,$(wildcard results/table2-paper/runs/fern_3v_*_s[0-9].json results/speed-error/runs/fern_3v_*.json \
  results/quality/runs/fern_3v_best-c5k_s0.json))
speed-error-paper:
	@dpkg -s gnuplot-nox >/dev/null 2>&1 || DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends gnuplot-nox
	/usr/bin/python3 pipelines/speed_error_paper.py results/speed-error $(SPEED_RECORDS)

# the paper-tables issue's runs that have a record, per table, scene and seed (a report)
paper-status:
	/usr/bin/python3 pipelines/paper_status.py results

# Table 2 (LLFF 3/6/9 views x 3DGS, NexusGS base, TAS-GS) as one make target per run:
# pipelines/table2.mk (VIEWS, METHODS, SEEDS, LAUNCH=... are passed through)
table2: all
	$(MAKE) -f pipelines/table2.mk DATA=$(DATA) MODELS=$(MODELS) BIN=$(BIN) THREADS=$(THREADS) table2

# Table 3 (Mip-NeRF 360 at 12/24 views; ../shared's beer capture when no mip360 scene is
# present) and the five ablation rows (LLFF, 3 views): pipelines/table3.mk, ablation.mk
table3: all
	$(MAKE) -f pipelines/table3.mk DATA=$(DATA) MODELS=$(MODELS) BIN=$(BIN) THREADS=$(THREADS) table3
ablation: all
	$(MAKE) -f pipelines/ablation.mk DATA=$(DATA) MODELS=$(MODELS) BIN=$(BIN) THREADS=$(THREADS) ablation

# the base-quality rows (NexusGS + each prior-free regularizer, LLFF, 3 views, validation
# frames scored beside the test views): pipelines/quality.mk
quality: all
	$(MAKE) -f pipelines/quality.mk DATA=$(DATA) MODELS=$(MODELS) BIN=$(BIN) THREADS=$(THREADS) quality

# the NexusGS base from four flow-init variants (DIS preset, forward-backward check), issue #3
flowinit: all
	DATA=$(DATA) BIN=$(BIN) THREADS=$(THREADS) RUNS=$(RUNS) bash pipelines/flowinit.sh

# the appearance GNN where it should act: a synthetic ring whose far side no training
# camera sees, 3 seeds, with and without gnn-refine (results/gnn-control; SEEDS, ITERS)
gnn-control: all
	BIN=$(BIN) THREADS=$(THREADS) $(if $(SEEDS),SEEDS="$(SEEDS)") $(if $(ITERS),ITERS=$(ITERS)) bash pipelines/gnn_control.sh

# from a folder of photos to a scored model: make photos PHOTOS=DIR [OUT=runs/photos] (pipelines/photos.mk)
photos: all
	$(MAKE) -f pipelines/photos.mk BIN=$(BIN) THREADS=$(THREADS) PHOTOS=$(PHOTOS) $(if $(OUT),OUT=$(OUT)) photos

clean:
	rm -rf $(BUILD) $(BIN)

# the LAUNCH= path for real: a single-node Slurm cluster on this machine runs a tiny table2
test-slurm: deps
	@missing=$$(for p in slurm-wlm munge; do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $$missing; fi
	$(MAKE) all
	bash tests/slurm.sh

# memcheck on a short train run, an eval and the PLY export (portable build only)
test-valgrind: deps
	@command -v valgrind >/dev/null || { DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends valgrind; }
	$(MAKE) all
	bash tests/valgrind.sh

# ---- fuzzing (issue #8): libFuzzer harnesses for every parser, built with clang and
# ASan+UBSan into build-fuzz/; `make fuzz FUZZ_TIME=1200` runs each for that many seconds
# from a copy of the committed seeds (tests/fuzz/corpus/<target>) and leaves any crashing
# input in tests/fuzz/crashes/<target>/. make test replays seeds and crashes with
# $(BUILD)/tests/fuzz_<target> (the same harness with a plain main, gcc).
FUZZ_TIME ?= 60
FUZZ_SAN := -fsanitize=address,undefined -fno-sanitize=vptr -fno-sanitize-recover=undefined -fno-omit-frame-pointer
FUZZ_BIN := $(FUZZ_TARGETS:%=build-fuzz/fuzz_%)
fuzz_macro = -DFUZZ_$(shell echo $(1) | tr a-z A-Z)
$(BUILD)/tests/fuzz_%: tests/fuzz.c $(BUILD)/libtasgs.a
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -DFUZZ_STANDALONE $(call fuzz_macro,$*) $< $(BUILD)/libtasgs.a $(LDLIBS) -o $@
lib: $(BUILD)/libtasgs.a
fuzz-deps: deps
	@missing=$$(for p in clang libclang-rt-14-dev libomp-14-dev; do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $$missing; fi
fuzz-lib: fuzz-deps
	$(MAKE) BUILD=build-fuzz CC=clang CXX=clang++ OPT=-O1 SAN="$(FUZZ_SAN)" SAN_C=-fsanitize=fuzzer-no-link lib
build-fuzz/fuzz_%: tests/fuzz.c fuzz-lib
	clang -O1 -g $(ARCH) $(FUZZ_SAN) -fsanitize=fuzzer -std=gnu11 -Wall -Werror=implicit-function-declaration $(LIB_INC) $(call fuzz_macro,$*) $< build-fuzz/libtasgs.a $(LDLIBS) -o $@
fuzz-build: $(FUZZ_BIN)
fuzz: fuzz-build
	FUZZ_TIME=$(FUZZ_TIME) bash tests/fuzz.sh $(FUZZ_TARGETS)
.PHONY: lib fuzz fuzz-deps fuzz-lib fuzz-build
