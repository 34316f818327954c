/* image_exr.c - float EXR writing through the OpenEXR C API (OpenEXRCore).
 * OpenEXR stores channels sorted by name, so the encoder's channel slots are matched
 * to the caller's planes by name, never by position. */
#include "image.h"
#include "core.h"
#include <openexr.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define EXR_TRY(call) do { exr_result_t rc_ = (call); if (rc_ != EXR_ERR_SUCCESS) { \
    err = tg_err("cannot write '%s': %s (%s)", path, exr_get_default_error_message(rc_), #call); goto done; } } while (0)

int image_write_exr(const char *path, int w, int h, int nch, const char *const *names,
                    const float *const *planes) {
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s.tmp.%d", path, (int)getpid());
    exr_context_t f = NULL;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    int err = 0, part = 0, started = 0;
    exr_encode_pipeline_t enc;
    memset(&enc, 0, sizeof enc);
    EXR_TRY(exr_start_write(&f, tmp, EXR_WRITE_FILE_DIRECTLY, &init));
    started = 1;
    EXR_TRY(exr_add_part(f, "render", EXR_STORAGE_SCANLINE, &part));
    EXR_TRY(exr_initialize_required_attr_simple(f, part, w, h, EXR_COMPRESSION_ZIP));
    for (int c = 0; c < nch; c++)
        EXR_TRY(exr_add_channel(f, part, names[c], EXR_PIXEL_FLOAT, EXR_PERCEPTUALLY_LINEAR, 1, 1));
    EXR_TRY(exr_write_header(f));
    int32_t spc = 1;
    EXR_TRY(exr_get_scanlines_per_chunk(f, part, &spc));
    int have_pipe = 0;
    for (int y = 0; y < h; y += spc) {
        exr_chunk_info_t ci;
        EXR_TRY(exr_write_scanline_chunk_info(f, part, y, &ci));
        if (!have_pipe) EXR_TRY(exr_encoding_initialize(f, part, &ci, &enc));
        else EXR_TRY(exr_encoding_update(f, part, &ci, &enc));
        for (int k = 0; k < enc.channel_count; k++) {
            exr_coding_channel_info_t *ch = &enc.channels[k];
            int src = -1;
            for (int c = 0; c < nch; c++) if (!strcmp(ch->channel_name, names[c])) src = c;
            if (src < 0) { err = tg_err("cannot write '%s': channel '%s' lost", path, ch->channel_name); goto done; }
            ch->encode_from_ptr = (const uint8_t *)(planes[src] + (size_t)ci.start_y * w);
            ch->user_pixel_stride = 4;
            ch->user_line_stride = 4 * w;
            ch->user_bytes_per_element = 4;
            ch->user_data_type = EXR_PIXEL_FLOAT;
        }
        if (!have_pipe) { EXR_TRY(exr_encoding_choose_default_routines(f, part, &enc)); have_pipe = 1; }
        EXR_TRY(exr_encoding_run(f, part, &enc));
    }
    if (have_pipe) exr_encoding_destroy(f, &enc);
    memset(&enc, 0, sizeof enc);
done:
    if (started) {
        if (enc.channels) exr_encoding_destroy(f, &enc);
        exr_result_t rc = exr_finish(&f);
        if (!err && rc != EXR_ERR_SUCCESS) err = tg_err("cannot write '%s': %s", path, exr_get_default_error_message(rc));
    }
    if (err) { unlink(tmp); return -1; }
    if (rename(tmp, path) != 0) { unlink(tmp); return tg_err("cannot rename '%s' to '%s'", tmp, path); }
    return 0;
}
