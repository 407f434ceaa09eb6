"""The Rust environment through the C ABI (ctypes), for tests that compare
the Python package's bytes with it."""

import ctypes
import os
import pathlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def library() -> ctypes.CDLL:
    path = os.environ.get("DRYSTACK_LIB", str(ROOT / "target" / "debug" / "libdrystack.so"))
    if not pathlib.Path(path).exists():
        pytest.fail(f"{path} not found: build the library first (cargo build), or set DRYSTACK_LIB")
    lib = ctypes.CDLL(path)
    lib.drystack_env_config_new.restype = ctypes.c_int32
    return lib


def maps(lib, seed, actions, episode_length=3, configure=None, rows=128, cols=128, side=32):
    """The overhead, goal and object maps' bytes after reset(seed) and the
    actions, in an environment of `episode_length` rocks; `configure(cfg)`
    sets further options on the configuration first."""
    c_float_p = ctypes.POINTER(ctypes.c_float)
    cfg = ctypes.c_void_p()
    assert lib.drystack_env_config_new(ctypes.byref(cfg)) == 0
    assert lib.drystack_env_config_set_episode_length(cfg, ctypes.c_uint32(episode_length)) == 0
    if configure is not None:
        configure(cfg)
    env = ctypes.c_void_p()
    assert lib.drystack_env_new(cfg, ctypes.byref(env)) == 0
    lib.drystack_env_config_free(cfg)
    assert lib.drystack_env_reset(env, ctypes.c_uint64(seed)) == 0
    result = (ctypes.c_char * 4096)()
    for a in actions:
        assert lib.drystack_env_step(env, ctypes.c_uint32(a), result) == 0
    o, g = np.zeros((rows, cols), np.float32), np.zeros((rows, cols), np.float32)
    b = np.zeros((side, side), np.float32)
    st = lib.drystack_env_maps(
        env,
        o.ctypes.data_as(c_float_p),
        ctypes.c_size_t(o.size),
        g.ctypes.data_as(c_float_p),
        ctypes.c_size_t(g.size),
        b.ctypes.data_as(c_float_p),
        ctypes.c_size_t(b.size),
    )
    assert st == 0
    lib.drystack_env_free(env)
    return o.tobytes() + g.tobytes() + b.tobytes()
