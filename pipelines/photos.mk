# pipelines/photos.mk - make photos PHOTOS=DIR [OUT=runs/photos]: from a folder of photos
# (DIR/images/, nothing else) to a scored model in OUT/:
#   colmap-import --sfm (COLMAP on the CPU; the reconstruction kept in OUT/work/sfm and
#   reused) -> train (plain 3DGS) -> eval-metrics (test views: every 8th registered photo,
#   renders and a contact sheet) -> export-ply
# Each stage is a file target written atomically through pipelines/stage.sh (as runs.mk's),
# so running the same make again redoes only what did not finish; an interrupted train
# resumes from its last --save-every checkpoint.
BIN ?= bin
THREADS ?= 2
OUT ?= runs/photos
VIEWS ?= 0
DOWNSAMPLE ?= 4
ITERS ?= 7000
SFM_FLAGS ?=
TRAIN_FLAGS ?=
# exec: a SIGTERM to make reaches stage.sh (see runs.mk)
STAGE = exec bash pipelines/stage.sh
ifeq ($(PHOTOS),)
$(error usage: make photos PHOTOS=DIR (DIR/images/ holds the photos) [OUT=runs/photos] [VIEWS=0] [DOWNSAMPLE=4] [ITERS=7000] [SFM_FLAGS=...] [TRAIN_FLAGS=...])
endif

.DELETE_ON_ERROR:
.PHONY: photos
photos: $(OUT)/metrics.json $(OUT)/model.ply
	@echo "photos: $(OUT)/metrics.json, renders in $(OUT)/renders, contact sheet $(OUT)/sheet.png, model $(OUT)/model.ply"
	@/usr/bin/python3 -c "import json; m = json.load(open('$(OUT)/metrics.json')); print('photos: test PSNR %.2f dB, SSIM %.4f over %d views' % (m['psnr'], m['ssim'], m['views']))"

$(OUT)/scene.bin:
	$(STAGE) $(@D) import $@ -- $(BIN)/colmap-import --sfm $(PHOTOS) --work $(@D)/work --views $(VIEWS) \
	  --downsample $(DOWNSAMPLE) --threads $(THREADS) $(SFM_FLAGS) --out $@
$(OUT)/model.ckpt: $(OUT)/scene.bin
	$(STAGE) $(@D) train $@.partial -- $(BIN)/train --scene $< --out $@.partial --iters $(ITERS) --threads $(THREADS) \
	  --save-every 500 $$([ -f $@.partial ] && echo --resume $@.partial) $(TRAIN_FLAGS) --quiet
	mv $@.partial $@
$(OUT)/metrics.json: $(OUT)/model.ckpt
	$(STAGE) $(@D) eval $@ -- $(BIN)/eval-metrics --scene $(@D)/scene.bin --ckpt $< --renders $(@D)/renders \
	  --sheet $(@D)/sheet.png --threads $(THREADS) --out $@
$(OUT)/model.ply: $(OUT)/model.ckpt
	$(STAGE) $(@D) export $@ -- $(BIN)/export-ply $< $@
