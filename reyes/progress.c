/* progress.c: see progress.h. */
#include "progress.h"

#include <unistd.h>

#include "stats.h"

void ry_progress_init(ry_progress *p, int enabled, long total, FILE *out)
{
    p->enabled = enabled;
    p->out = out ? out : stderr;
    p->tty = isatty(fileno(p->out));
    p->total = total > 0 ? total : 1;
    p->done = 0;
    p->last_pct = -1;
    p->t0 = ry_now();
    pthread_mutex_init(&p->mu, NULL);
}

static void show(ry_progress *p, int pct)
{
    if (p->tty) {
        char bar[41];
        int n = pct * 40 / 100;
        for (int k = 0; k < 40; k++)
            bar[k] = k < n ? '=' : ' ';
        bar[40] = 0;
        double el = ry_now() - p->t0;
        double eta = pct > 0 ? el * (100 - pct) / pct : 0;
        fprintf(p->out, "\r[%s] %3d%%  %.1fs elapsed, %.1fs left ", bar, pct, el, eta);
    } else if (pct % 5 == 0) {
        fprintf(p->out, "R90000 %3d%%\n", pct);
    }
    fflush(p->out);
}

void ry_progress_step(ry_progress *p)
{
    if (!p->enabled)
        return;
    pthread_mutex_lock(&p->mu);
    p->done++;
    int pct = (int)(p->done * 100 / p->total);
    if (pct != p->last_pct) {
        p->last_pct = pct;
        show(p, pct);
    }
    pthread_mutex_unlock(&p->mu);
}

void ry_progress_finish(ry_progress *p)
{
    if (!p->enabled)
        return;
    pthread_mutex_lock(&p->mu);
    if (p->last_pct != 100)
        show(p, 100);
    if (p->tty)
        fprintf(p->out, "\n");
    pthread_mutex_unlock(&p->mu);
}

void ry_progress_destroy(ry_progress *p) { pthread_mutex_destroy(&p->mu); }
