/* replay_main.c: a plain driver for the libFuzzer targets.
 * SPDX-License-Identifier: Apache-2.0
 *
 * Calls LLVMFuzzerTestOneInput once on the contents of each file named on
 * the command line, so that a committed corpus can be replayed under any
 * build (normal, ASan, valgrind) without libFuzzer.  Exit status 0 when
 * every input ran, 1 if a file cannot be read; a crash is the target's. */
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int replay(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "replay: cannot open %s\n", path);
        return 1;
    }
    size_t cap = 1 << 16, n = 0;
    uint8_t *buf = malloc(cap);
    for (;;) {
        if (!buf) {
            fclose(f);
            fprintf(stderr, "replay: out of memory reading %s\n", path);
            return 1;
        }
        if (n == cap) {
            uint8_t *nb = realloc(buf, cap * 2);
            if (!nb)
                free(buf);
            buf = nb;
            cap *= 2;
            continue;
        }
        size_t got = fread(buf + n, 1, cap - n, f);
        if (got == 0)
            break;
        n += got;
    }
    int bad = ferror(f);
    fclose(f);
    if (bad) {
        free(buf);
        fprintf(stderr, "replay: read error on %s\n", path);
        return 1;
    }
    LLVMFuzzerTestOneInput(buf, n);
    free(buf);
    return 0;
}

int main(int argc, char **argv)
{
    int failed = 0, ran = 0;
    for (int i = 1; i < argc; i++) {
        if (replay(argv[i]))
            failed++;
        else
            ran++;
    }
    fprintf(stderr, "replay: %d input%s run, %d unreadable\n", ran, ran == 1 ? "" : "s", failed);
    return failed ? 1 : 0;
}
