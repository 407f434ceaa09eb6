/* The header compiles standalone as C11 with every warning an error. */
#include "drystack.h"

int main(void) {
    drystack_status st = drystack_abi_version() == DRYSTACK_ABI_VERSION ? DRYSTACK_OK : DRYSTACK_ERR_STATE;
    struct drystack_pose p = {{0, 0, 0}, {0, 0, 0, 1}};
    drystack_drop_result r;
    (void)r;
    return (st == DRYSTACK_OK && p.orientation_xyzw[3] == 1.0) ? 0 : 1;
}
