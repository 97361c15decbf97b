/* progress.h: progress of a render, shown while it runs.
 *
 * On a terminal a live bar on one line; otherwise PRMan-style lines
 * "R90000  42%" at every 5 %, so logs of batch renders stay readable.
 * Thread-safe; silent unless enabled. */
#ifndef RY_PROGRESS_H
#define RY_PROGRESS_H

#include <pthread.h>
#include <stdio.h>

typedef struct ry_progress {
    int enabled, tty;
    long total, done;
    int last_pct;
    double t0;
    FILE *out;
    pthread_mutex_t mu;
} ry_progress;

void ry_progress_init(ry_progress *p, int enabled, long total, FILE *out);
void ry_progress_step(ry_progress *p);
void ry_progress_finish(ry_progress *p);
void ry_progress_destroy(ry_progress *p);

#endif
