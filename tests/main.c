/* main.c: the test runner's entry point: Criterion's own, but for how it
 * ends.
 *
 * Under AddressSanitizer every process checks for leaks when it exits.  A
 * test's process does so after Criterion has counted the test, so its
 * report cannot fail the test: make test fails the run instead when any
 * report appears (Makefile).  The runner's own check would report the few
 * bytes Criterion keeps until the end, not ours, so the runner ends with
 * _exit and skips it. */
#include <criterion/criterion.h>
#include <stdio.h>
#include <unistd.h>

int main(int argc, char *argv[])
{
    struct criterion_test_set *tests = criterion_initialize();
    int ok = 1;
    if (criterion_handle_args(argc, argv, true))
        ok = criterion_run_all_tests(tests);
    criterion_finalize(tests);
    fflush(NULL);
    _exit(ok ? 0 : 1);
}
