/* imgout_exr.c: OpenEXR files, written through OpenEXRCore's C API.
 *
 * Why not through OpenImageIO like the other formats: on Debian 12 loading
 * OpenImageIO maps some 260 libraries (OpenVDB, GDAL, OpenCV, FFmpeg...)
 * and costs about 120 MB of resident memory and 0.4 s of CPU before the
 * first pixel is written, more than the whole renderer needs for a 1080p
 * frame.  OpenImageIO writes EXR with OpenEXR anyway; OpenEXRCore is that
 * library's own C layer, needs only zlib, and costs nothing to load.
 *
 * The file matches what OpenImageIO wrote before: one scanline part, ZIP
 * compression (16 rows a chunk), increasing Y, the data window inside the
 * display window for crops, and the metadata as string attributes.  Chunks
 * are compressed on up to `threads` threads, each writing its chunk when
 * the ones before it are in the file. */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <openexr.h>

#include "imgout_exr.h"

typedef struct exr_job {
    const ry_img_spec *spec;
    exr_context_t ctx;
    int chunk_rows;            /* rows per chunk (16 for ZIP) */
    const unsigned char *rows; /* the strip: interleaved float rows */
    int nchunks;               /* chunks in this strip */
    /* per chunk: where it goes, filled in order on the calling thread */
    exr_chunk_info_t *info;
    exr_result_t *rc;
    int *chan_of;              /* EXR channel (sorted by name) -> our channel */
    pthread_mutex_t lock;
    pthread_cond_t turn;       /* signalled when a chunk has been written */
    int next;                  /* next chunk of the strip to encode */
    int written;               /* chunks of the file written so far */
    int failed;                /* a chunk failed: the others stop waiting */
} exr_job;

typedef struct exr_errbuf {
    char msg[256];
} exr_errbuf;

static void on_error(exr_const_context_t ctx, exr_result_t code, const char *msg)
{
    void *ud = NULL;
    if (exr_get_user_data(ctx, &ud) == EXR_ERR_SUCCESS && ud) {
        exr_errbuf *e = ud;
        if (!e->msg[0]) /* the first message is the cause, later ones echo it */
            snprintf(e->msg, sizeof e->msg, "%s", msg ? msg : exr_get_default_error_message(code));
    }
}

/* Chunks of a scanline file go to it in order.  The library asks this
 * routine to wait when a chunk is ready to be written before the one ahead
 * of it, so chunks are compressed in parallel and written in turn. */
static exr_result_t wait_turn(exr_encode_pipeline_t *enc)
{
    exr_job *j = enc->encoding_user_data;
    pthread_mutex_lock(&j->lock);
    while (!j->failed && j->written != enc->chunk.idx)
        pthread_cond_wait(&j->turn, &j->lock);
    int failed = j->failed;
    pthread_mutex_unlock(&j->lock);
    return failed ? EXR_ERR_INCORRECT_CHUNK : EXR_ERR_SUCCESS;
}

static exr_result_t encode_chunk(exr_job *j, int k, exr_encode_pipeline_t *enc, int *started)
{
    exr_result_t rc = *started ? exr_encoding_update(j->ctx, 0, &j->info[k], enc)
                               : exr_encoding_initialize(j->ctx, 0, &j->info[k], enc);
    if (rc != EXR_ERR_SUCCESS)
        return rc;
    const ry_img_spec *s = j->spec;
    size_t px = (size_t)s->nchannels * sizeof(float);
    const unsigned char *row = j->rows + (size_t)k * j->chunk_rows * s->width * px;
    for (int c = 0; c < enc->channel_count; c++) {
        exr_coding_channel_info_t *ch = &enc->channels[c];
        ch->encode_from_ptr = row + (size_t)j->chan_of[c] * sizeof(float);
        ch->user_pixel_stride = (int32_t)px;
        ch->user_line_stride = (int32_t)(px * s->width);
        ch->user_data_type = EXR_PIXEL_FLOAT;
        ch->user_bytes_per_element = sizeof(float);
    }
    /* exr_encoding_update clears the routines, so they are chosen again */
    rc = exr_encoding_choose_default_routines(j->ctx, 0, enc);
    if (rc != EXR_ERR_SUCCESS)
        return rc;
    *started = 1;
    enc->yield_until_ready_fn = wait_turn;
    enc->encoding_user_data = j;
    rc = exr_encoding_run(j->ctx, 0, enc);
    pthread_mutex_lock(&j->lock);
    if (rc == EXR_ERR_SUCCESS)
        j->written = j->info[k].idx + 1;
    else
        j->failed = 1;
    pthread_cond_broadcast(&j->turn);
    pthread_mutex_unlock(&j->lock);
    return rc;
}

static void *encode_worker(void *arg)
{
    exr_job *j = arg;
    exr_encode_pipeline_t enc;
    memset(&enc, 0, sizeof enc);
    int started = 0;
    for (;;) {
        pthread_mutex_lock(&j->lock);
        int k = j->next++;
        pthread_mutex_unlock(&j->lock);
        if (k >= j->nchunks)
            break;
        j->rc[k] = encode_chunk(j, k, &enc, &started);
    }
    if (started)
        exr_encoding_destroy(j->ctx, &enc);
    return NULL;
}

/* Sets up the header: channels, windows, compression and metadata. */
static exr_result_t define_part(exr_context_t ctx, const ry_img_spec *s, exr_pixel_type_t pt)
{
    int part = 0;
    exr_result_t rc = exr_add_part(ctx, "", EXR_STORAGE_SCANLINE, &part);
    if (rc != EXR_ERR_SUCCESS)
        return rc;
    int fw = s->full_width > 0 ? s->full_width : s->width;
    int fh = s->full_width > 0 ? s->full_height : s->height;
    exr_attr_box2i_t display, data;
    display.min.x = display.min.y = 0;
    display.max.x = fw - 1;
    display.max.y = fh - 1;
    data.min.x = s->x_origin;
    data.min.y = s->y_origin;
    data.max.x = s->x_origin + s->width - 1;
    data.max.y = s->y_origin + s->height - 1;
    exr_attr_v2f_t center;
    center.x = center.y = 0.f;
    rc = exr_initialize_required_attr(ctx, part, &display, &data, 1.f, &center, 1.f,
                                      EXR_LINEORDER_INCREASING_Y, EXR_COMPRESSION_ZIP);
    static const char *const rgba[] = {"R", "G", "B", "A"};
    for (int c = 0; rc == EXR_ERR_SUCCESS && c < s->nchannels; c++) {
        const char *name = s->channel_names ? s->channel_names[c]
                           : s->nchannels == 1 ? "Y" : c < 4 ? rgba[c] : "C";
        rc = exr_add_channel(ctx, part, name, pt, EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1);
    }
    for (int k = 0; rc == EXR_ERR_SUCCESS && k < s->nmeta; k++)
        rc = exr_attr_set_string(ctx, part, s->meta[k].key, s->meta[k].value);
    return rc;
}

/* For every EXR channel (the library keeps them sorted by name) the index
 * of the channel in our interleaved rows. */
static int map_channels(exr_context_t ctx, const ry_img_spec *s, int *chan_of)
{
    const exr_attr_chlist_t *cl = NULL;
    if (exr_get_channels(ctx, 0, &cl) != EXR_ERR_SUCCESS || cl->num_channels != s->nchannels)
        return -1;
    static const char *const rgba[] = {"R", "G", "B", "A"};
    for (int e = 0; e < cl->num_channels; e++) {
        chan_of[e] = -1;
        for (int c = 0; c < s->nchannels && chan_of[e] < 0; c++) {
            const char *name = s->channel_names ? s->channel_names[c]
                               : s->nchannels == 1 ? "Y" : c < 4 ? rgba[c] : "C";
            if (!strcmp(name, cl->entries[e].name.str))
                chan_of[e] = c;
        }
        if (chan_of[e] < 0)
            return -1;
    }
    return 0;
}

int ry_exr_write(const char *path, const char *out_path, const ry_img_spec *spec,
                 ry_img_fill_fn fill, void *ud, int threads, ry_err *err)
{
    if (spec->type != RY_PIX_HALF && spec->type != RY_PIX_FLOAT)
        return ry_errf(err, RY_EINVAL, "%s: EXR pixels must be half or float", path);
    exr_errbuf eb = {{0}};
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = on_error;
    init.user_data = &eb;
    init.zip_level = 4; /* OpenImageIO's level: files of the same size as before */
    exr_context_t ctx = NULL;
    exr_result_t rc = exr_start_write(&ctx, out_path, EXR_WRITE_FILE_DIRECTLY, &init);
    if (rc != EXR_ERR_SUCCESS) {
        exr_finish(&ctx);
        return ry_errf(err, RY_EIO, "%s: cannot open for writing: %s", path,
                       eb.msg[0] ? eb.msg : exr_get_default_error_message(rc));
    }
    exr_pixel_type_t pt = spec->type == RY_PIX_HALF ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT;
    rc = define_part(ctx, spec, pt);
    if (rc == EXR_ERR_SUCCESS)
        rc = exr_write_header(ctx);
    int chunk_rows = 16;
    if (rc == EXR_ERR_SUCCESS)
        rc = exr_get_scanlines_per_chunk(ctx, 0, &chunk_rows);
    int chan_of[64];
    if (rc == EXR_ERR_SUCCESS && (spec->nchannels > 64 || map_channels(ctx, spec, chan_of))) {
        snprintf(eb.msg, sizeof eb.msg, "channel names must be distinct");
        rc = EXR_ERR_INVALID_ARGUMENT;
    }
    /* Strips of whole chunks, a few per thread: enough to keep the threads
     * busy, never the whole image. */
    if (threads < 1)
        threads = 1;
    if (threads > 16)
        threads = 16;
    int strip_chunks = 4 * threads;
    int strip = strip_chunks * chunk_rows;
    size_t rowbytes = (size_t)spec->width * spec->nchannels * sizeof(float);
    unsigned char *buf = rc == EXR_ERR_SUCCESS ? malloc(rowbytes * strip) : NULL;
    exr_chunk_info_t *info = calloc((size_t)strip_chunks, sizeof *info);
    exr_result_t *crc = calloc((size_t)strip_chunks, sizeof *crc);
    int failed_fill = 0;
    if (rc == EXR_ERR_SUCCESS && (!buf || !info || !crc))
        rc = EXR_ERR_OUT_OF_MEMORY;
    exr_job j = {.spec = spec, .ctx = ctx, .chunk_rows = chunk_rows, .rows = buf,
                 .info = info, .rc = crc, .chan_of = chan_of};
    pthread_mutex_init(&j.lock, NULL);
    pthread_cond_init(&j.turn, NULL);
    for (int y0 = 0; rc == EXR_ERR_SUCCESS && y0 < spec->height; y0 += strip) {
        int n = spec->height - y0 < strip ? spec->height - y0 : strip;
        if (fill(ud, y0, n, buf) != 0) {
            failed_fill = 1;
            rc = EXR_ERR_OUT_OF_MEMORY;
            break;
        }
        j.nchunks = (n + chunk_rows - 1) / chunk_rows;
        j.next = 0;
        for (int k = 0; rc == EXR_ERR_SUCCESS && k < j.nchunks; k++)
            rc = exr_write_scanline_chunk_info(ctx, 0, spec->y_origin + y0 + k * chunk_rows,
                                               &info[k]);
        if (rc != EXR_ERR_SUCCESS)
            break;
        pthread_t tid[16];
        int started = 0;
        int want = threads < j.nchunks ? threads : j.nchunks;
        for (; started < want - 1; started++)
            if (pthread_create(&tid[started], NULL, encode_worker, &j) != 0)
                break;
        encode_worker(&j); /* this thread works too */
        for (int t = 0; t < started; t++)
            pthread_join(tid[t], NULL);
        for (int k = 0; rc == EXR_ERR_SUCCESS && k < j.nchunks; k++)
            rc = crc[k];
    }
    pthread_cond_destroy(&j.turn);
    pthread_mutex_destroy(&j.lock);
    free(buf);
    free(info);
    free(crc);
    exr_result_t frc = exr_finish(&ctx);
    if (rc == EXR_ERR_SUCCESS)
        rc = frc;
    if (failed_fill)
        return ry_errf(err, RY_ENOMEM, "%s: could not prepare the image rows", path);
    if (rc != EXR_ERR_SUCCESS)
        return ry_errf(err, RY_EIO, "%s: write failed: %s", path,
                       eb.msg[0] ? eb.msg : exr_get_default_error_message(rc));
    return 0;
}
