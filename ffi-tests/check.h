/* Tiny assertion helpers shared by the C ffi tests. */
#ifndef DRYSTACK_FFI_CHECK_H
#define DRYSTACK_FFI_CHECK_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int g_failures = 0;
static int g_checks = 0;

#define CHECK(cond)                                                          \
    do {                                                                     \
        ++g_checks;                                                          \
        if (!(cond)) {                                                       \
            ++g_failures;                                                    \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, \
                    #cond);                                                  \
        }                                                                    \
    } while (0)

#define CHECK_STATUS(expr, expected)                                               \
    do {                                                                           \
        int32_t st_ = (int32_t)(expr);                                             \
        ++g_checks;                                                                \
        if (st_ != (int32_t)(expected)) {                                          \
            ++g_failures;                                                          \
            fprintf(stderr, "%s:%d: %s returned %d (%s), expected %d; last error: %s\n", \
                    __FILE__, __LINE__, #expr, st_, drystack_status_str(st_),      \
                    (int)(expected), drystack_last_error());                       \
        }                                                                          \
    } while (0)

static int finish(const char* name) {
    printf("%s: %d passed, %d failed\n", name, g_checks - g_failures, g_failures);
    return g_failures == 0 ? 0 : 1;
}

#endif
