/* log.c: levelled, counted, thread-safe messages.
 *
 * Warn-once keys live in a small open-addressing set of strdup'ed keys that
 * grows by doubling; it is only touched under the mutex. */
#include "log.h"

#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

struct ry_log {
    FILE *out;
    ry_verbosity level;
    int nerrors, nwarnings;
    pthread_mutex_t mu;
    char **keys; /* open addressing; NULL = empty */
    size_t nkeys, capkeys;
};

ry_log *ry_log_new(FILE *out, ry_verbosity level)
{
    ry_log *log = calloc(1, sizeof *log);
    if (!log)
        return NULL;
    log->out = out ? out : stderr;
    log->level = level;
    pthread_mutex_init(&log->mu, NULL);
    return log;
}

void ry_log_free(ry_log *log)
{
    if (!log)
        return;
    for (size_t i = 0; i < log->capkeys; i++)
        free(log->keys[i]);
    free(log->keys);
    pthread_mutex_destroy(&log->mu);
    free(log);
}

void ry_log_set_level(ry_log *log, ry_verbosity level) { log->level = level; }
ry_verbosity ry_log_level(const ry_log *log) { return log->level; }
int ry_log_errors(const ry_log *log) { return log->nerrors; }
int ry_log_warnings(const ry_log *log) { return log->nwarnings; }

static void emit(ry_log *log, const char *kind, const char *file, int line, int col,
                 const char *fmt, va_list ap)
{
    char place[512] = "";
    if (file && line > 0 && col > 0)
        snprintf(place, sizeof place, "%s:%d:%d: ", file, line, col);
    else if (file && line > 0)
        snprintf(place, sizeof place, "%s:%d: ", file, line);
    else if (file)
        snprintf(place, sizeof place, "%s: ", file);
    char msg[2048];
    vsnprintf(msg, sizeof msg, fmt, ap);
    fprintf(log->out, "%s%s%s\n", place, kind, msg);
    fflush(log->out);
}

void ry_log_error(ry_log *log, const char *file, int line, int col, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    pthread_mutex_lock(&log->mu);
    log->nerrors++;
    emit(log, "error: ", file, line, col, fmt, ap);
    pthread_mutex_unlock(&log->mu);
    va_end(ap);
}

void ry_log_warn(ry_log *log, const char *file, int line, int col, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    pthread_mutex_lock(&log->mu);
    log->nwarnings++;
    if (log->level >= RY_NORMAL)
        emit(log, "warning: ", file, line, col, fmt, ap);
    pthread_mutex_unlock(&log->mu);
    va_end(ap);
}

/* A message without a place, printed from level `at` up. */
static void say(ry_log *log, ry_verbosity at, const char *kind, const char *fmt, va_list ap)
{
    if (log->level < at)
        return;
    pthread_mutex_lock(&log->mu);
    emit(log, kind, NULL, 0, 0, fmt, ap);
    pthread_mutex_unlock(&log->mu);
}

void ry_log_info(ry_log *log, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    say(log, RY_NORMAL, "", fmt, ap);
    va_end(ap);
}

void ry_log_verbose(ry_log *log, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    say(log, RY_VERBOSE, "", fmt, ap);
    va_end(ap);
}

void ry_log_debug(ry_log *log, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    say(log, RY_DEBUG, "debug: ", fmt, ap);
    va_end(ap);
}

static uint64_t hash_str(const char *s)
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (; *s; s++)
        h = (h ^ (unsigned char)*s) * 0x100000001b3ull;
    return h;
}

/* Returns 1 if key was newly added, 0 if present, -1 on OOM (caller prints). */
static int key_insert(ry_log *log, const char *key)
{
    if (2 * (log->nkeys + 1) > log->capkeys) {
        size_t ncap = log->capkeys ? 2 * log->capkeys : 64;
        char **nk = calloc(ncap, sizeof *nk);
        if (!nk)
            return -1;
        for (size_t i = 0; i < log->capkeys; i++) {
            if (!log->keys[i])
                continue;
            size_t j = hash_str(log->keys[i]) & (ncap - 1);
            while (nk[j])
                j = (j + 1) & (ncap - 1);
            nk[j] = log->keys[i];
        }
        free(log->keys);
        log->keys = nk;
        log->capkeys = ncap;
    }
    size_t j = hash_str(key) & (log->capkeys - 1);
    while (log->keys[j]) {
        if (strcmp(log->keys[j], key) == 0)
            return 0;
        j = (j + 1) & (log->capkeys - 1);
    }
    log->keys[j] = strdup(key);
    if (!log->keys[j])
        return -1;
    log->nkeys++;
    return 1;
}

int ry_log_warn_once(ry_log *log, const char *key, const char *file, int line, int col,
                     const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    pthread_mutex_lock(&log->mu);
    int fresh = key_insert(log, key) != 0;
    if (fresh) {
        log->nwarnings++;
        if (log->level >= RY_NORMAL)
            emit(log, "warning: ", file, line, col, fmt, ap);
    }
    pthread_mutex_unlock(&log->mu);
    va_end(ap);
    return fresh;
}
