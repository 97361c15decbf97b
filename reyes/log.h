/* log.h: levelled messages for one render.
 *
 * A ry_log belongs to one run of the renderer (no global state).  It counts
 * errors and warnings, can drop repeats of a warning keyed by a string
 * ("warn once per texture file"), and is safe to call from any thread: each
 * message is written in one call under the log's own mutex. */
#ifndef RY_LOG_H
#define RY_LOG_H

#include <stdio.h>

typedef enum { RY_QUIET = 0, RY_NORMAL = 1, RY_VERBOSE = 2, RY_DEBUG = 3 } ry_verbosity;

typedef struct ry_log ry_log;

/* Creates a log writing to out (usually stderr).  Returns NULL on OOM. */
ry_log *ry_log_new(FILE *out, ry_verbosity level);
void ry_log_free(ry_log *log);
void ry_log_set_level(ry_log *log, ry_verbosity level);
ry_verbosity ry_log_level(const ry_log *log);

/* "file:line:col: error: ..." style messages.  file may be NULL (no place);
 * line or col 0 leaves that part out.  Errors are always printed; warnings
 * unless quiet; info at normal; verbose at verbose; debug at debug level. */
void ry_log_error(ry_log *log, const char *file, int line, int col, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));
void ry_log_warn(ry_log *log, const char *file, int line, int col, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));
void ry_log_info(ry_log *log, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* At -v and above: what a run did, a line per file, frame and loaded shader. */
void ry_log_verbose(ry_log *log, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
void ry_log_debug(ry_log *log, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Like ry_log_warn, but only the first call with a given key prints.
 * Returns 1 if it printed. */
int ry_log_warn_once(ry_log *log, const char *key, const char *file, int line, int col,
                     const char *fmt, ...) __attribute__((format(printf, 6, 7)));

int ry_log_errors(const ry_log *log);
int ry_log_warnings(const ry_log *log);

#endif
