/* Minimal assertion counting for the fragtex C tests: each CHECK counts one
 * pass or one failure; check_report() prints "N passed, N failed" alone on
 * a line (CI counts it) and returns the process exit status. */
#ifndef FRAGTEX_TEST_CHECK_H
#define FRAGTEX_TEST_CHECK_H

#include <math.h>
#include <stdio.h>

static int check_passed = 0;
static int check_failed = 0;

#define CHECK(cond)                                                          \
    do {                                                                     \
        if (cond) {                                                          \
            check_passed++;                                                  \
        } else {                                                             \
            check_failed++;                                                  \
            fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, \
                    #cond);                                                  \
        }                                                                    \
    } while (0)

/* |a - b| <= tol, printing both values on failure. */
#define CHECK_NEAR(a, b, tol)                                                \
    do {                                                                     \
        double check_a_ = (double)(a), check_b_ = (double)(b);               \
        if (fabs(check_a_ - check_b_) <= (tol)) {                            \
            check_passed++;                                                  \
        } else {                                                             \
            check_failed++;                                                  \
            fprintf(stderr, "%s:%d: CHECK_NEAR failed: %s = %.9g, %s = %.9g (tol %g)\n", \
                    __FILE__, __LINE__, #a, check_a_, #b, check_b_,          \
                    (double)(tol));                                          \
        }                                                                    \
    } while (0)

/* A call returns the expected status; on mismatch print the last error. */
#define CHECK_STATUS(call, expected)                                         \
    do {                                                                     \
        FragtexStatus check_s_ = (call);                                     \
        if (check_s_ == (expected)) {                                        \
            check_passed++;                                                  \
        } else {                                                             \
            check_failed++;                                                  \
            fprintf(stderr, "%s:%d: %s returned %s, expected %s (%s)\n",     \
                    __FILE__, __LINE__, #call,                               \
                    fragtex_status_name((int)check_s_),                      \
                    fragtex_status_name((int)(expected)),                    \
                    fragtex_last_error());                                   \
        }                                                                    \
    } while (0)

/* Size of a file in bytes, -1 if it cannot be opened (the tests that
 * write, truncate or damage files check it). */
static inline long check_file_size(const char *path) {
    FILE *f = fopen(path, "rb");
    long n;
    if (!f) return -1;
    fseek(f, 0, SEEK_END);
    n = ftell(f);
    fclose(f);
    return n;
}

static int check_report(void) {
    printf("%d passed, %d failed\n", check_passed, check_failed);
    return check_failed == 0 ? 0 : 1;
}

#endif
