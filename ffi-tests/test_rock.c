/* The rock part of the C ABI: generate, standard set, mesh copy, mass
 * properties, files, free; with NULL pointers, short buffers and unwritable
 * paths. */
#include "drystack.h"
#include "check.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static void test_generate_and_read(void) {
    drystack_rock* rock = NULL;
    CHECK_STATUS(drystack_rock_generate(0.75, 3, 0.0625, 42, &rock), DRYSTACK_OK);
    CHECK(rock != NULL);

    size_t nv = 0, nt = 0;
    CHECK_STATUS(drystack_rock_counts(rock, &nv, &nt), DRYSTACK_OK);
    CHECK(nv >= 4 && nt == 2 * nv - 4); /* a closed convex triangulation */

    double* v = malloc(3 * nv * sizeof(double));
    uint32_t* t = malloc(3 * nt * sizeof(uint32_t));
    CHECK_STATUS(drystack_rock_mesh(rock, v, 3 * nv, t, 3 * nt), DRYSTACK_OK);
    double max_extent = 0;
    for (int k = 0; k < 3; ++k) {
        double lo = 1e9, hi = -1e9;
        for (size_t i = 0; i < nv; ++i) {
            lo = fmin(lo, v[3 * i + k]);
            hi = fmax(hi, v[3 * i + k]);
        }
        max_extent = fmax(max_extent, hi - lo);
        CHECK(fabs(lo + hi) < 1e-6); /* centred at the origin */
    }
    CHECK(max_extent <= 0.125 + 1e-9);
    for (size_t i = 0; i < 3 * nt; ++i) CHECK(t[i] < nv);

    /* short buffers: an error, and nothing written */
    v[0] = 12345.0;
    CHECK_STATUS(drystack_rock_mesh(rock, v, 3 * nv - 1, t, 3 * nt), DRYSTACK_ERR_BUFFER_TOO_SMALL);
    CHECK(v[0] == 12345.0);
    CHECK_STATUS(drystack_rock_mesh(rock, v, 3 * nv, t, 3 * nt - 1), DRYSTACK_ERR_BUFFER_TOO_SMALL);
    CHECK(strstr(drystack_last_error(), "need") != NULL);
    CHECK_STATUS(drystack_rock_mesh(rock, NULL, 3 * nv, t, 3 * nt), DRYSTACK_ERR_NULL_POINTER);

    double mass = 0, com[3], inertia[9];
    CHECK_STATUS(drystack_rock_mass_properties(rock, &mass, com, inertia), DRYSTACK_OK);
    CHECK(mass > 0.1 && mass < 2.0);
    CHECK(inertia[1] == inertia[3] && inertia[2] == inertia[6] && inertia[5] == inertia[7]);
    CHECK(inertia[0] > 0 && inertia[4] > 0 && inertia[8] > 0);
    CHECK_STATUS(drystack_rock_mass_properties(rock, NULL, com, inertia), DRYSTACK_ERR_NULL_POINTER);

    /* deterministic: the same arguments give the same mesh */
    drystack_rock* again = NULL;
    CHECK_STATUS(drystack_rock_generate(0.75, 3, 0.0625, 42, &again), DRYSTACK_OK);
    double* v2 = malloc(3 * nv * sizeof(double));
    uint32_t* t2 = malloc(3 * nt * sizeof(uint32_t));
    CHECK_STATUS(drystack_rock_mesh(again, v2, 3 * nv, t2, 3 * nt), DRYSTACK_OK);
    CHECK_STATUS(drystack_rock_mesh(rock, v, 3 * nv, t, 3 * nt), DRYSTACK_OK);
    CHECK(memcmp(v, v2, 3 * nv * sizeof(double)) == 0);
    CHECK(memcmp(t, t2, 3 * nt * sizeof(uint32_t)) == 0);
    drystack_rock_free(again);
    free(v2);
    free(t2);

    /* files, and an unwritable path */
    char obj[256], urdf[256];
    snprintf(obj, sizeof obj, "/tmp/drystack-ffi-rock-%d.obj", (int)getpid());
    snprintf(urdf, sizeof urdf, "/tmp/drystack-ffi-rock-%d.urdf", (int)getpid());
    CHECK_STATUS(drystack_rock_write_obj(rock, obj), DRYSTACK_OK);
    CHECK_STATUS(drystack_rock_write_urdf(rock, urdf, obj + 5), DRYSTACK_OK);
    FILE* f = fopen(urdf, "r");
    CHECK(f != NULL);
    if (f) {
        char buf[4096] = {0};
        size_t n = fread(buf, 1, sizeof buf - 1, f);
        fclose(f);
        CHECK(n > 0 && strstr(buf, "<lateral_friction value=\"0.6\"/>") != NULL);
    }
    remove(obj);
    remove(urdf);
    CHECK_STATUS(drystack_rock_write_obj(rock, "/nonexistent/dir/rock.obj"), DRYSTACK_ERR_IO);
    CHECK(strstr(drystack_last_error(), "/nonexistent/dir/rock.obj") != NULL);
    CHECK_STATUS(drystack_rock_write_urdf(rock, "/nonexistent/dir/rock.urdf", "rock.obj"), DRYSTACK_ERR_IO);
    CHECK_STATUS(drystack_rock_write_obj(rock, NULL), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_rock_write_urdf(rock, urdf, NULL), DRYSTACK_ERR_NULL_POINTER);

    free(v);
    free(t);
    drystack_rock_free(rock);
}

static void test_errors_and_standard(void) {
    drystack_rock* rock = (drystack_rock*)0x1;
    CHECK_STATUS(drystack_rock_generate(0.0, 3, 0.0625, 1, &rock), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "irregularity") != NULL);
    CHECK(rock == (drystack_rock*)0x1); /* untouched on failure */
    CHECK_STATUS(drystack_rock_generate(1.5, 3, 0.0625, 1, &rock), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_rock_generate(NAN, 3, 0.0625, 1, &rock), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_rock_generate(0.5, 3, -1.0, 1, &rock), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_rock_generate(0.5, 3, 0.0625, 1, NULL), DRYSTACK_ERR_NULL_POINTER);

    size_t nv, nt;
    CHECK_STATUS(drystack_rock_counts(NULL, &nv, &nt), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_rock_standard(5500, &rock), DRYSTACK_ERR_OUT_OF_RANGE);
    CHECK_STATUS(drystack_rock_standard(0, NULL), DRYSTACK_ERR_NULL_POINTER);

    drystack_rock* a = NULL;
    drystack_rock* b = NULL;
    CHECK_STATUS(drystack_rock_standard(5499, &a), DRYSTACK_OK);
    CHECK_STATUS(drystack_rock_standard(5499, &b), DRYSTACK_OK);
    double ma = 0, mb = 0, c[3], in[9];
    CHECK_STATUS(drystack_rock_mass_properties(a, &ma, c, in), DRYSTACK_OK);
    CHECK_STATUS(drystack_rock_mass_properties(b, &mb, c, in), DRYSTACK_OK);
    CHECK(ma == mb && ma > 0);
    drystack_rock_free(a);
    drystack_rock_free(b);
    drystack_rock_free(NULL); /* accepted */
}

/* A caller's mesh (a scan): an 8 x 5 x 3 cm box at 2 500 kg/m^3 weighs
 * 0.3 kg with its centre of mass at the box's centre; a mesh that is open,
 * inside out or not finite, or a bad density, is refused. */
static void test_from_mesh(void) {
    const double v[8 * 3] = {
        0.00, 0.00, 0.00, 0.08, 0.00, 0.00, 0.00, 0.05, 0.00, 0.08, 0.05, 0.00,
        0.00, 0.00, 0.03, 0.08, 0.00, 0.03, 0.00, 0.05, 0.03, 0.08, 0.05, 0.03,
    };
    uint32_t t[12 * 3] = {
        0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6, 0, 1, 5, 0, 5, 4,
        2, 6, 7, 2, 7, 3, 0, 4, 6, 0, 6, 2, 1, 3, 7, 1, 7, 5,
    };
    drystack_rock* r = NULL;
    CHECK_STATUS(drystack_rock_from_mesh(v, 8, t, 12, 2500.0, 0.6, &r), DRYSTACK_OK);
    double mass = 0, com[3] = {0, 0, 0}, inertia[9];
    CHECK_STATUS(drystack_rock_mass_properties(r, &mass, com, inertia), DRYSTACK_OK);
    CHECK(fabs(mass - 0.3) < 1e-9);
    CHECK(fabs(com[0] - 0.04) < 1e-12 && fabs(com[1] - 0.025) < 1e-12 && fabs(com[2] - 0.015) < 1e-12);
    /* I_zz of a box: m (a^2 + b^2) / 12. */
    CHECK(fabs(inertia[8] - 0.3 * (0.08 * 0.08 + 0.05 * 0.05) / 12.0) < 1e-12);
    size_t nv = 0, nt = 0;
    CHECK_STATUS(drystack_rock_counts(r, &nv, &nt), DRYSTACK_OK);
    CHECK(nv == 8 && nt == 12);
    drystack_rock_free(r);

    drystack_rock* bad = NULL;
    CHECK_STATUS(drystack_rock_from_mesh(v, 8, t, 11, 2500.0, 0.6, &bad), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "not closed") != NULL);
    CHECK_STATUS(drystack_rock_from_mesh(v, 8, t, 12, -1.0, 0.6, &bad), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "density") != NULL);
    CHECK_STATUS(drystack_rock_from_mesh(v, 8, t, 12, 2500.0, NAN, &bad), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_rock_from_mesh(NULL, 8, t, 12, 2500.0, 0.6, &bad), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_rock_from_mesh(v, 8, t, 12, 2500.0, 0.6, NULL), DRYSTACK_ERR_NULL_POINTER);
    /* Inside out: every triangle reversed. */
    for (int k = 0; k < 12; ++k) {
        uint32_t x = t[3 * k + 1];
        t[3 * k + 1] = t[3 * k + 2];
        t[3 * k + 2] = x;
    }
    CHECK_STATUS(drystack_rock_from_mesh(v, 8, t, 12, 2500.0, 0.6, &bad), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "no volume") != NULL);
    t[0] = 99;
    CHECK_STATUS(drystack_rock_from_mesh(v, 8, t, 12, 2500.0, 0.6, &bad), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(bad == NULL);
}

/* A real scan (IBOIS/EPFL, MIT) as its scanner wrote it: binary PLY, in
 * millimetres, 0.73 m from its frame's origin. Read in its own units, it
 * weighs what trimesh computes (9.8016 kg at 2 700 kg/m^3), its centre of
 * mass in the scan's frame is at (0.72598, 0.38637, 0.32569) m, and the
 * wrong units, an open scan and a missing file are refused. */
static void test_from_file(void) {
    const char* root = getenv("DRYSTACK_FIXTURES");
    char path[1024];
    snprintf(path, sizeof path, "%s/scanned/stone_E34_mm.ply", root ? root : "../shared/fixtures");
    FILE* f = fopen(path, "rb");
    if (!f) {
        printf("SKIPPED test_from_file: %s not found\n", path);
        return;
    }
    fclose(f);
    drystack_rock* r = NULL;
    CHECK_STATUS(drystack_rock_from_file(path, "mm", 2700.0, 0.6, &r), DRYSTACK_OK);
    double mass = 0, com[3], inertia[9], offset[3];
    CHECK_STATUS(drystack_rock_mass_properties(r, &mass, com, inertia), DRYSTACK_OK);
    CHECK(fabs(mass - 9.8016) < 1e-3);
    CHECK_STATUS(drystack_rock_source_offset(r, offset), DRYSTACK_OK);
    const double want[3] = {0.72598, 0.38637, 0.32569};
    for (int k = 0; k < 3; ++k) CHECK(fabs(com[k] + offset[k] - want[k]) < 1e-5);
    CHECK_STATUS(drystack_rock_source_offset(r, NULL), DRYSTACK_ERR_NULL_POINTER);
    /* 0.80 of its hull's volume: simulated as convex pieces. */
    size_t pieces = 0;
    CHECK_STATUS(drystack_rock_convex_pieces(r, &pieces), DRYSTACK_OK);
    CHECK(pieces > 1 && pieces <= 16);
    CHECK_STATUS(drystack_rock_convex_pieces(r, NULL), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_rock_convex_pieces(NULL, &pieces), DRYSTACK_ERR_NULL_POINTER);
    /* Its resting faces, most probable first (trimesh: 8, from 0.417). */
    double probs[16];
    size_t n_poses = 0;
    CHECK_STATUS(drystack_rock_stable_poses(r, probs, 16, &n_poses), DRYSTACK_OK);
    CHECK(n_poses == 8);
    double total = 0;
    for (size_t k = 0; k < n_poses; ++k) {
        total += probs[k];
        if (k > 0) CHECK(probs[k] <= probs[k - 1]);
    }
    CHECK(fabs(total - 1.0) < 1e-9 && fabs(probs[0] - 0.4173) < 1e-3);
    CHECK_STATUS(drystack_rock_stable_poses(r, NULL, 0, &n_poses), DRYSTACK_OK);
    CHECK_STATUS(drystack_rock_stable_poses(r, probs, 16, NULL), DRYSTACK_ERR_NULL_POINTER);
    /* Turned onto its second face: the same stone, and its scan's pose back. */
    drystack_rock* side = NULL;
    CHECK_STATUS(drystack_rock_resting(r, 1, &side), DRYSTACK_OK);
    double side_mass = 0, side_com[3], side_inertia[9];
    CHECK_STATUS(drystack_rock_mass_properties(side, &side_mass, side_com, side_inertia), DRYSTACK_OK);
    CHECK(side_mass == mass);
    drystack_pose at = {{0.2, 0.3, 0.1}, {0.0, 0.0, 0.0, 1.0}}, scan;
    CHECK_STATUS(drystack_rock_source_pose(side, &at, &scan), DRYSTACK_OK);
    /* The scan's frame is turned: its quaternion is not the identity. */
    CHECK(fabs(scan.orientation_xyzw[3]) < 1.0 - 1e-6);
    CHECK_STATUS(drystack_rock_source_pose(r, &at, &scan), DRYSTACK_OK);
    CHECK(scan.orientation_xyzw[3] == 1.0);
    for (int k = 0; k < 3; ++k) CHECK(fabs(scan.position[k] - (at.position[k] - com[k] - offset[k])) < 1e-12);
    at.orientation_xyzw[3] = 2.0;
    CHECK_STATUS(drystack_rock_source_pose(r, &at, &scan), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_rock_source_pose(r, NULL, &scan), DRYSTACK_ERR_NULL_POINTER);
    drystack_rock* none = NULL;
    CHECK_STATUS(drystack_rock_resting(r, 8, &none), DRYSTACK_ERR_OUT_OF_RANGE);
    CHECK(none == NULL);
    drystack_rock_free(side);
    drystack_rock_free(r);
    /* A generated rock is convex: one piece, its hull. */
    CHECK_STATUS(drystack_rock_generate(0.5, 3, 0.0625, 7, &r), DRYSTACK_OK);
    CHECK_STATUS(drystack_rock_convex_pieces(r, &pieces), DRYSTACK_OK);
    CHECK(pieces == 1);
    drystack_rock_free(r);
    /* NULL units: decided from the size (mm here). */
    CHECK_STATUS(drystack_rock_from_file(path, NULL, 2700.0, 0.6, &r), DRYSTACK_OK);
    drystack_rock_free(r);

    drystack_rock* bad = NULL;
    CHECK_STATUS(drystack_rock_from_file(path, "m", 2700.0, 0.6, &bad), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "units mm") != NULL);
    CHECK_STATUS(drystack_rock_from_file(path, "inches", 2700.0, 0.6, &bad), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(drystack_rock_from_file(path, "mm", 0.0, 0.6, &bad), DRYSTACK_ERR_INVALID_ARGUMENT);
    snprintf(path, sizeof path, "%s/scanned/stone_A13_mm_open.ply", root ? root : "../shared/fixtures");
    CHECK_STATUS(drystack_rock_from_file(path, "auto", 2700.0, 0.6, &bad), DRYSTACK_ERR_INVALID_ARGUMENT);
    CHECK(strstr(drystack_last_error(), "not closed") != NULL);
    CHECK_STATUS(drystack_rock_from_file("no/such/stone.ply", "auto", 2700.0, 0.6, &bad), DRYSTACK_ERR_IO);
    CHECK_STATUS(drystack_rock_from_file(NULL, "auto", 2700.0, 0.6, &bad), DRYSTACK_ERR_NULL_POINTER);
    CHECK_STATUS(drystack_rock_from_file(path, "auto", 2700.0, 0.6, NULL), DRYSTACK_ERR_NULL_POINTER);
    CHECK(bad == NULL);
}

int main(void) {
    test_from_mesh();
    test_from_file();
    test_generate_and_read();
    test_errors_and_standard();
    return finish("test_rock");
}
