// The header compiles standalone as C++17, and its types have the layout the
// library was built with.
#include "drystack.h"

#include <cstdio>
#include <cstring>
#include <type_traits>

static_assert(sizeof(drystack_status) == 4, "drystack_status is 32-bit");
static_assert(std::is_same<std::underlying_type<drystack_status>::type, int32_t>::value, "int32_t status");
static_assert(sizeof(drystack_pose) == 7 * sizeof(double), "drystack_pose layout");
static_assert(std::is_standard_layout<drystack_drop_result>::value, "C layout");
static_assert(offsetof(drystack_drop_result, steps_controlled) == 3 * sizeof(drystack_pose), "result layout");
static_assert(offsetof(drystack_placement_error, exact) == 5 * sizeof(double), "placement error layout");
static_assert(sizeof(drystack_spread) == 3 * sizeof(double), "spread layout");

int main() {
    int failures = 0;
    if (std::strcmp(drystack_status_str(DRYSTACK_ERR_NULL_POINTER), "DRYSTACK_ERR_NULL_POINTER: a required pointer was NULL") != 0) {
        std::fprintf(stderr, "status string mismatch\n");
        ++failures;
    }
    drystack_status st = drystack_drop(nullptr, nullptr, 0.0, 0.0, nullptr, nullptr);
    if (st != DRYSTACK_ERR_NULL_POINTER || std::strlen(drystack_last_error()) == 0) {
        std::fprintf(stderr, "expected a NULL-pointer error, got %d\n", static_cast<int>(st));
        ++failures;
    }
    std::printf("header_cpp: %d passed, %d failed\n", 2 - failures, failures);
    return failures == 0 ? 0 : 1;
}
