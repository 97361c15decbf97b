/* imgout_exr.c: OpenEXR files, written through OpenEXRCore's C API.
 *
 * Why not through OpenImageIO like the other formats: on Debian 12 loading
 * OpenImageIO maps some 260 libraries (OpenVDB, GDAL, OpenCV, FFmpeg...)
 * and costs about 120 MB of resident memory and 0.4 s of CPU before the
 * first pixel is written, more than the whole renderer needs for a 1080p
 * frame.  OpenImageIO writes EXR with OpenEXR anyway; OpenEXRCore is that
 * library's own C layer, needs only zlib, and costs nothing to load; its
 * ZIP chunks are deflated here with libdeflate instead (deflate_chunk).
 *
 * The file matches what OpenImageIO wrote before: one scanline part, ZIP
 * compression (16 rows a chunk) unless the Display asks for another,
 * increasing Y, the data window inside the
 * display window for crops, and the metadata as string attributes.  On up
 * to `threads` threads, each takes the next chunk, fills its rows and
 * compresses them; chunks reach the file in order (flush_ready).  A thread
 * holds one chunk's rows, never the image. */
#ifdef __SSE2__
#include <emmintrin.h>
#endif
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include <libdeflate.h>
#include <openexr.h>

#include "imgout_exr.h"

typedef struct kept {
    void *bytes;
    uint64_t n;
    int ready;
} kept;

typedef struct exr_job {
    const ry_img_spec *spec;
    exr_context_t ctx;
    ry_img_fill_fn fill;
    void *ud;
    int chunk_rows;            /* rows per chunk (16 for ZIP) */
    int nchunks;
    exr_chunk_info_t *info;    /* per chunk: where it goes, set up before the threads */
    int *chan_of;              /* EXR channel (sorted by name) -> our channel */
    struct kept *kept;         /* per chunk: its encoded bytes until written */
    int ahead;                 /* chunks that may be encoded beyond the written ones */
    pthread_mutex_t lock;
    pthread_cond_t turn;       /* signalled when chunks have been written */
    int next;                  /* next chunk to take */
    int written;               /* chunks written so far */
    exr_result_t rc;           /* the first failure; the others stop waiting */
    int fill_failed;
    struct exr_errbuf *eb;
} exr_job;

typedef struct exr_errbuf {
    atomic_int claimed; /* the first message is the cause, later ones echo it */
    char msg[256];
} exr_errbuf;

/* The write this thread is doing, for on_error.  Not the context's user
 * data: OpenEXRCore calls the handler with the context's lock held (a
 * duplicate channel name in exr_add_channel), and exr_get_user_data takes
 * that lock again, so asking for it there deadlocked the render. */
static _Thread_local exr_errbuf *current_errbuf;

static void on_error(exr_const_context_t ctx, exr_result_t code, const char *msg)
{
    (void)ctx;
    exr_errbuf *e = current_errbuf;
    if (e && atomic_exchange(&e->claimed, 1) == 0)
        snprintf(e->msg, sizeof e->msg, "%s", msg ? msg : exr_get_default_error_message(code));
}

/* Chunks of a scanline file go to it in order, but compressing them takes
 * uneven time (empty rows are quick).  So the library's write step only
 * keeps the encoded bytes (keep_chunk; its wait-for-turn hook, asked
 * before every write, has nothing to wait for), and whichever thread
 * completes the next chunk in order writes every chunk that is ready
 * (flush_ready): no thread waits for a slow chunk ahead of it. */
static exr_result_t no_wait(exr_encode_pipeline_t *enc)
{
    (void)enc;
    return EXR_ERR_SUCCESS;
}

/* What one encoding thread keeps for its ZIP chunks: a libdeflate
 * compressor and two buffers of a chunk's packed size. */
typedef struct deflater {
    struct libdeflate_compressor *c;
    uint8_t *scratch, *out;
    size_t cap;
    size_t n; /* bytes in out for the chunk being encoded, 0 if it did not shrink */
} deflater;

/* What the pipeline's hooks get for one chunk. */
typedef struct chunk_ctx {
    kept *k;
    deflater *d;
} chunk_ctx;

/* EXR's ZIP preparation of n packed bytes into dst: the even bytes, then
 * the odd ones (the two bytes of a half apart), then every byte replaced
 * by its difference from the one before it plus 128, modulo 256. */
static void zip_prepare(const uint8_t *src, size_t n, uint8_t *dst)
{
    uint8_t *even = dst, *odd = dst + (n + 1) / 2;
    size_t i = 0;
#ifdef __SSE2__
    const __m128i lo = _mm_set1_epi16(0xff);
    for (; i + 32 <= n; i += 32) {
        __m128i a = _mm_loadu_si128((const __m128i *)(const void *)(src + i));
        __m128i b = _mm_loadu_si128((const __m128i *)(const void *)(src + i + 16));
        _mm_storeu_si128((__m128i *)(void *)(even + i / 2),
                         _mm_packus_epi16(_mm_and_si128(a, lo), _mm_and_si128(b, lo)));
        _mm_storeu_si128((__m128i *)(void *)(odd + i / 2),
                         _mm_packus_epi16(_mm_srli_epi16(a, 8), _mm_srli_epi16(b, 8)));
    }
#endif
    for (; i < n; i += 2) {
        even[i / 2] = src[i];
        if (i + 1 < n)
            odd[i / 2] = src[i + 1];
    }
    /* back to front, so each byte's predecessor is still the original */
    size_t k = n;
#ifdef __SSE2__
    const __m128i bias = _mm_set1_epi8((char)0x80);
    for (; k >= 17; k -= 16) {
        __m128i cur = _mm_loadu_si128((const __m128i *)(const void *)(dst + k - 16));
        __m128i prev = _mm_loadu_si128((const __m128i *)(const void *)(dst + k - 17));
        _mm_storeu_si128((__m128i *)(void *)(dst + k - 16),
                         _mm_add_epi8(_mm_sub_epi8(cur, prev), bias));
    }
#endif
    for (; k > 1; k--)
        dst[k - 1] = (uint8_t)(dst[k - 1] - dst[k - 2] + 128);
}

/* The pipeline's compress step for ZIP and ZIPS.  The library's own (3.1)
 * runs zlib, which for the torus benchmark's 1080p frame was 11% of a
 * one-thread render's instructions (writing the image, 15%); libdeflate
 * writes the same zlib format in about half the time and 2% fewer bytes at
 * its level 4 (OpenEXR 3.2 moved to it for the same reason).  The result
 * stays in the deflater for keep_chunk. */
#define DEFLATE_LEVEL 4
static exr_result_t deflate_chunk(exr_encode_pipeline_t *enc)
{
    chunk_ctx *cc = enc->encoding_user_data;
    deflater *d = cc->d;
    size_t n = enc->packed_bytes;
    d->n = 0;
    enc->compressed_bytes = 0;
    if (!d->c && !(d->c = libdeflate_alloc_compressor(DEFLATE_LEVEL)))
        return EXR_ERR_OUT_OF_MEMORY;
    if (d->cap < n) {
        free(d->scratch);
        free(d->out);
        d->scratch = malloc(n);
        d->out = malloc(n);
        d->cap = d->scratch && d->out ? n : 0;
        if (!d->cap)
            return EXR_ERR_OUT_OF_MEMORY;
    }
    zip_prepare(enc->packed_buffer, n, d->scratch);
    /* 0 when it would not fit in n bytes: then the chunk is kept as packed */
    d->n = libdeflate_zlib_compress(d->c, d->scratch, n, d->out, n);
    enc->compressed_bytes = d->n;
    return EXR_ERR_SUCCESS;
}

/* A chunk that does not shrink is kept as packed, which is how readers
 * tell (packed size == unpacked size) that it is not compressed. */
static exr_result_t keep_chunk(exr_encode_pipeline_t *enc)
{
    chunk_ctx *cc = enc->encoding_user_data;
    kept *k = cc->k;
    int compressed = enc->compressed_bytes && enc->compressed_bytes < enc->packed_bytes;
    const void *src = !compressed ? enc->packed_buffer
                      : cc->d->n  ? cc->d->out /* deflate_chunk's */
                                  : enc->compressed_buffer;
    size_t n = compressed ? enc->compressed_bytes : enc->packed_bytes;
    k->bytes = malloc(n ? n : 1);
    if (!k->bytes)
        return EXR_ERR_OUT_OF_MEMORY;
    memcpy(k->bytes, src, n);
    k->n = n;
    return EXR_ERR_SUCCESS;
}

/* With j->lock held: writes the chunks that are ready, in order. */
static void flush_ready(exr_job *j)
{
    while (j->rc == EXR_ERR_SUCCESS && j->written < j->nchunks && j->kept[j->written].ready) {
        kept *k = &j->kept[j->written];
        j->rc = exr_write_scanline_chunk(j->ctx, 0, j->info[j->written].start_y, k->bytes, k->n);
        free(k->bytes);
        k->bytes = NULL;
        j->written++;
    }
}

/* Fills chunk k's rows into buf and encodes them into j->kept[k], which
 * flush_ready writes once the chunks before it are out. */
static exr_result_t do_chunk(exr_job *j, int k, unsigned char *buf, exr_encode_pipeline_t *enc,
                             deflater *d, int *started, int *fill_failed)
{
    const ry_img_spec *s = j->spec;
    int y0 = k * j->chunk_rows;
    int n = s->height - y0 < j->chunk_rows ? s->height - y0 : j->chunk_rows;
    if (j->fill(j->ud, y0, n, buf) != 0) {
        *fill_failed = 1;
        return EXR_ERR_OUT_OF_MEMORY;
    }
    exr_result_t rc = *started ? exr_encoding_update(j->ctx, 0, &j->info[k], enc)
                               : exr_encoding_initialize(j->ctx, 0, &j->info[k], enc);
    if (rc != EXR_ERR_SUCCESS)
        return rc;
    *started = 1;
    size_t px = (size_t)s->nchannels * sizeof(float);
    for (int c = 0; c < enc->channel_count; c++) {
        exr_coding_channel_info_t *ch = &enc->channels[c];
        ch->encode_from_ptr = buf + (size_t)j->chan_of[c] * sizeof(float);
        ch->user_pixel_stride = (int32_t)px;
        ch->user_line_stride = (int32_t)(px * s->width);
        ch->user_data_type = EXR_PIXEL_FLOAT;
        ch->user_bytes_per_element = sizeof(float);
    }
    /* exr_encoding_update clears the routines, so they are chosen again */
    rc = exr_encoding_choose_default_routines(j->ctx, 0, enc);
    if (rc != EXR_ERR_SUCCESS)
        return rc;
    enc->yield_until_ready_fn = no_wait;
    enc->write_fn = keep_chunk;
    chunk_ctx cc = {&j->kept[k], d};
    d->n = 0;
    exr_compression_t comp = EXR_COMPRESSION_NONE;
    if (exr_get_compression(j->ctx, 0, &comp) == EXR_ERR_SUCCESS &&
        (comp == EXR_COMPRESSION_ZIP || comp == EXR_COMPRESSION_ZIPS))
        enc->compress_fn = deflate_chunk;
    enc->encoding_user_data = &cc;
    return exr_encoding_run(j->ctx, 0, enc);
}

static void *encode_worker(void *arg)
{
    exr_job *j = arg;
    current_errbuf = j->eb;
    const ry_img_spec *s = j->spec;
    unsigned char *buf = malloc((size_t)s->width * s->nchannels * sizeof(float) * j->chunk_rows);
    exr_encode_pipeline_t enc;
    memset(&enc, 0, sizeof enc);
    deflater d = {0};
    int started = 0;
    for (;;) {
        pthread_mutex_lock(&j->lock);
        /* bounded: never more than `ahead` chunks kept unwritten */
        while (j->rc == EXR_ERR_SUCCESS && j->next < j->nchunks && j->next >= j->written + j->ahead)
            pthread_cond_wait(&j->turn, &j->lock);
        int k = j->rc == EXR_ERR_SUCCESS ? j->next++ : j->nchunks;
        pthread_mutex_unlock(&j->lock);
        if (k >= j->nchunks)
            break;
        int fill_failed = 0;
        exr_result_t rc = buf ? do_chunk(j, k, buf, &enc, &d, &started, &fill_failed)
                              : EXR_ERR_OUT_OF_MEMORY;
        pthread_mutex_lock(&j->lock);
        if (rc == EXR_ERR_SUCCESS) {
            j->kept[k].ready = 1;
            flush_ready(j);
        } else if (j->rc == EXR_ERR_SUCCESS) {
            j->rc = rc;
            j->fill_failed = fill_failed;
        }
        pthread_cond_broadcast(&j->turn);
        pthread_mutex_unlock(&j->lock);
    }
    if (started)
        exr_encoding_destroy(j->ctx, &enc);
    libdeflate_free_compressor(d.c);
    free(d.scratch);
    free(d.out);
    free(buf);
    return NULL;
}

/* In the order of exr_compression_t. */
static const char *const compressions[] = {"none", "rle",  "zips", "zip",  "piz",
                                           "pxr24", "b44", "b44a", "dwaa", "dwab"};

int ry_exr_compression(const char *name)
{
    for (int k = 0; k < (int)(sizeof compressions / sizeof *compressions); k++)
        if (!strcasecmp(name, compressions[k]))
            return k < EXR_COMPRESSION_DWAA ? k : -2; /* OpenEXRCore 3.1 cannot write DWA */
    return -1;
}

/* Channel c's name: the spec's, else R G B A (or Y for one channel). */
static const char *channel_name(const ry_img_spec *s, int c)
{
    static const char *const rgba[] = {"R", "G", "B", "A"};
    return s->channel_names ? s->channel_names[c] : s->nchannels == 1 ? "Y" : c < 4 ? rgba[c] : "C";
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
    int comp = s->compression ? ry_exr_compression(s->compression) : EXR_COMPRESSION_ZIP;
    if (comp < 0)
        return EXR_ERR_INVALID_ARGUMENT; /* ry_img_check_compression said so before the render */
    float par = s->pixel_aspect > 0 ? s->pixel_aspect : 1.f;
    rc = exr_initialize_required_attr(ctx, part, &display, &data, par, &center, 1.f,
                                      EXR_LINEORDER_INCREASING_Y, (exr_compression_t)comp);
    for (int c = 0; rc == EXR_ERR_SUCCESS && c < s->nchannels; c++)
        rc = exr_add_channel(ctx, part, channel_name(s, c), pt, EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1);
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
    for (int e = 0; e < cl->num_channels; e++) {
        chan_of[e] = -1;
        for (int c = 0; c < s->nchannels && chan_of[e] < 0; c++)
            if (!strcmp(channel_name(s, c), cl->entries[e].name.str))
                chan_of[e] = c;
        if (chan_of[e] < 0)
            return -1;
    }
    return 0;
}

static int write_exr(const char *path, const char *out_path, const ry_img_spec *spec,
                     ry_img_fill_fn fill, void *ud, int threads, ry_err *err)
{
    if (spec->type != RY_PIX_HALF && spec->type != RY_PIX_FLOAT)
        return ry_errf(err, RY_EINVAL, "%s: EXR pixels must be half or float", path);
    exr_errbuf eb;
    memset(&eb, 0, sizeof eb);
    atomic_init(&eb.claimed, 0);
    current_errbuf = &eb;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = on_error;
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
    int *chan_of = malloc((size_t)(spec->nchannels > 0 ? spec->nchannels : 1) * sizeof *chan_of);
    if (rc == EXR_ERR_SUCCESS && !chan_of) {
        snprintf(eb.msg, sizeof eb.msg, "out of memory");
        rc = EXR_ERR_OUT_OF_MEMORY;
    }
    if (rc == EXR_ERR_SUCCESS && map_channels(ctx, spec, chan_of)) {
        snprintf(eb.msg, sizeof eb.msg, "channel names must be distinct");
        rc = EXR_ERR_INVALID_ARGUMENT;
    }
    if (threads < 1)
        threads = 1;
    if (threads > 64)
        threads = 64;
    exr_job j = {.spec = spec, .ctx = ctx, .fill = fill, .ud = ud, .chunk_rows = chunk_rows, .eb = &eb,
                 .chan_of = chan_of};
    j.nchunks = (spec->height + chunk_rows - 1) / chunk_rows;
    j.ahead = 4 * threads;
    j.info = rc == EXR_ERR_SUCCESS ? calloc((size_t)j.nchunks, sizeof *j.info) : NULL;
    j.kept = rc == EXR_ERR_SUCCESS ? calloc((size_t)j.nchunks, sizeof *j.kept) : NULL;
    if (rc == EXR_ERR_SUCCESS && (!j.info || !j.kept))
        rc = EXR_ERR_OUT_OF_MEMORY;
    for (int k = 0; rc == EXR_ERR_SUCCESS && k < j.nchunks; k++)
        rc = exr_write_scanline_chunk_info(ctx, 0, spec->y_origin + k * chunk_rows, &j.info[k]);
    if (rc == EXR_ERR_SUCCESS) {
        pthread_mutex_init(&j.lock, NULL);
        pthread_cond_init(&j.turn, NULL);
        pthread_t tid[64];
        int started = 0;
        int want = threads < j.nchunks ? threads : j.nchunks;
        for (; started < want - 1; started++)
            if (pthread_create(&tid[started], NULL, encode_worker, &j) != 0)
                break;
        encode_worker(&j); /* this thread works too */
        for (int t = 0; t < started; t++)
            pthread_join(tid[t], NULL);
        pthread_cond_destroy(&j.turn);
        pthread_mutex_destroy(&j.lock);
        rc = j.rc;
    }
    for (int k = 0; j.kept && k < j.nchunks; k++)
        free(j.kept[k].bytes); /* chunks encoded but not written after a failure */
    free(j.info);
    free(j.kept);
    free(chan_of);
    exr_result_t frc = exr_finish(&ctx);
    if (rc == EXR_ERR_SUCCESS)
        rc = frc;
    if (j.fill_failed)
        return ry_errf(err, RY_ENOMEM, "%s: could not prepare the image rows", path);
    if (rc != EXR_ERR_SUCCESS)
        return ry_errf(err, RY_EIO, "%s: write failed: %s", path,
                       eb.msg[0] ? eb.msg : exr_get_default_error_message(rc));
    return 0;
}

int ry_exr_write(const char *path, const char *out_path, const ry_img_spec *spec,
                 ry_img_fill_fn fill, void *ud, int threads, ry_err *err)
{
    int rc = write_exr(path, out_path, spec, fill, ud, threads, err);
    current_errbuf = NULL; /* it pointed into write_exr's frame */
    return rc;
}
