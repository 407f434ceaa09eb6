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
    drystack_drop_result r;

    printf("drystack %s (C ABI %u)\n", drystack_version(), drystack_abi_version());
    /* The rock from its mesh, at granite's density (kg/m^3) and the rocks' friction. */
    drystack_rock* rock = NULL;
    drystack_status st = drystack_rock_from_mesh(v, 6, t, 8, 2700.0, 0.6, &rock);
    if (st == DRYSTACK_OK) st = drystack_drop(rock, NULL, 0.25, 0.25, NULL, &r); /* NULL: exact physics */
    if (st != DRYSTACK_OK) {
        fprintf(stderr, "drop failed: %s: %s\n", drystack_status_str(st), drystack_last_error());
        drystack_rock_free(rock);
        return 1;
    }
    printf("placed at z = %.5f m; rests at (%.5f, %.5f, %.5f) m after %llu + %llu steps%s\n",
           r.placing_pose.position[2], r.final_pose.position[0], r.final_pose.position[1],
           r.final_pose.position[2], (unsigned long long)r.steps_controlled,
           (unsigned long long)r.steps_free, r.truncated ? " (truncated)" : "");
    drystack_rock_free(rock);

    /* Bad input is a status and a message, never a crash. */
    rock = NULL;
    st = drystack_rock_from_mesh(v, 6, t, 8, -1.0, 0.6, &rock);
    printf("negative density -> %s (%s)\n", drystack_status_str(st), drystack_last_error());
    return st == DRYSTACK_ERR_INVALID_ARGUMENT ? 0 : 1;
}
