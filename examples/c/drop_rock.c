/* A C controller's view of drystack: drop a rock on the ground and read the
 * pose where it rests. Build against include/drystack.h and libdrystack:
 *
 *   cc -std=c11 -I include examples/c/drop_rock.c -L target/release -ldrystack \
 *      -Wl,-rpath,target/release -o drop_rock && ./drop_rock
 */
#include <stdio.h>

#include "drystack.h"

int main(void) {
    /* A squashed octahedron: 6 vertices, 8 faces, counter-clockwise from outside. */
    const double v[6 * 3] = {0.05, 0, 0, -0.05, 0, 0, 0, 0.05, 0, 0, -0.05, 0, 0, 0, 0.03, 0, 0, -0.03};
    const uint32_t t[8 * 3] = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
    const double com[3] = {0, 0, 0};
    drystack_drop_result r;

    printf("drystack %s (C ABI %u)\n", drystack_version(), drystack_abi_version());
    drystack_status st = drystack_drop(v, 6, t, 8, 0.3, com, 0.6, 0.25, 0.25, NULL, &r);
    if (st != DRYSTACK_OK) {
        fprintf(stderr, "drop failed: %s: %s\n", drystack_status_str(st), drystack_last_error());
        return 1;
    }
    printf("placed at z = %.5f m; rests at (%.5f, %.5f, %.5f) m after %llu + %llu steps\n",
           r.placing_pose.position[2], r.final_pose.position[0], r.final_pose.position[1],
           r.final_pose.position[2], (unsigned long long)r.steps_controlled,
           (unsigned long long)r.steps_free);

    /* Bad input is a status and a message, never a crash. */
    st = drystack_drop(v, 6, t, 8, -1.0, com, 0.6, 0.25, 0.25, NULL, &r);
    printf("negative mass -> %s (%s)\n", drystack_status_str(st), drystack_last_error());
    return st == DRYSTACK_ERR_INVALID_ARGUMENT ? 0 : 1;
}
