/* Internal panics through the C ABI. Run with DRYSTACK_INJECT_PANIC=N in
 * the environment, every N-th call panics inside the library: it must come
 * back as DRYSTACK_ERR_INTERNAL with a message, and the library must go on
 * working, the retried call giving what it would have given. The program
 * prints an episode's results; the test compares them with a run without
 * injection. */
#include "drystack.h"
#include "check.h"

static int internal = 0;

#define RETRY(expr)                                                                  \
    do {                                                                             \
        int32_t rst_;                                                                 \
        int rtries_ = 0;                                                              \
        while ((rst_ = (int32_t)(expr)) == DRYSTACK_ERR_INTERNAL) {                   \
            ++internal;                                                              \
            CHECK(strstr(drystack_last_error(), "internal error") != NULL);          \
            CHECK(strstr(drystack_last_error(), "DRYSTACK_INJECT_PANIC") != NULL);   \
            if (++rtries_ > 20) break;                                                \
        }                                                                            \
        CHECK_STATUS(rst_, DRYSTACK_OK);                                              \
    } while (0)

int main(int argc, char** argv) {
    int rocks = argc > 1 ? atoi(argv[1]) : 4;
    drystack_env_config* cfg = NULL;
    RETRY(drystack_env_config_new(&cfg));
    RETRY(drystack_env_config_set_episode_length(cfg, (uint32_t)rocks));
    drystack_env* env = NULL;
    RETRY(drystack_env_new(cfg, &env));
    drystack_env_config_free(cfg);
    drystack_policy* policy = NULL;
    RETRY(drystack_policy_new("cross-correlation", 7, &policy));
    RETRY(drystack_env_reset(env, 11));
    static float overhead[128 * 128], goal[128 * 128], object[32 * 32];
    for (int t = 0; t < rocks; ++t) {
        RETRY(drystack_env_maps(env, overhead, 128 * 128, goal, 128 * 128, object, 32 * 32));
        uint32_t action = 0;
        RETRY(drystack_policy_act(policy, overhead, 128, 128, goal, object, 32, &action, NULL, 0, NULL));
        drystack_step_result r;
        RETRY(drystack_env_step(env, action, &r));
        printf("step %d: action %u reward %.17g iou %.17g ad %.17g\n", t, action, r.reward, r.iou, r.ad);
    }
    drystack_rock* rock = NULL;
    RETRY(drystack_rock_standard(3, &rock));
    size_t nv = 0, nt = 0;
    RETRY(drystack_rock_counts(rock, &nv, &nt));
    printf("rock 3: %zu vertices, %zu triangles\n", nv, nt);
    drystack_rock_free(rock);
    drystack_policy_free(policy);
    drystack_env_free(env);
    printf("internal errors caught: %d\n", internal);
    return finish("test_panic");
}
