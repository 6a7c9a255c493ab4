"""``EntryGuidanceRange-v1`` flies bit for bit as before its speed work (issue 10, v1 speed).

The reference numbers were produced by the env at commit d62242e, before the step's arrays
moved into one buffer, the noise table was drawn lazily and ``numpy.cross`` was replaced: the
first 5 cases of ``agents/cases/v1_test_200.json``, a constant 45 deg bank and a bank sequence
with reversals. Per episode: the first 16 hex digits of a sha256 over every observation's bytes
and every reward (float64 bytes), the step count, J, the deploy miss [m], the navigation floor
[m] and the peak crew load [g], compared exactly (``benchmarks/v1_identity.py`` does the same
for 20 cases, the predictor-corrector and every info value).

Bit for bit holds on the machine the reference was made on. Another CPU's libm and vector
kernels round a few last bits differently (an AMD EPYC: J and the miss agree to 1e-14, the
hash does not), so the hash is compared only where the step count and every number agree
bit for bit; elsewhere the numbers are held to 1e-11 relative and the step count exactly.
A change meant to keep every bit (a refactoring of the kernels) is checked with
``ENTRY_GYM_BITWISE=1`` set on the reference machine: the hash is then always compared.
"""

from __future__ import annotations

import copy
import hashlib
import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from entry_gym.envs.dispersions import read_case_file
from entry_gym.envs.entry_guidance_v1 import EntryGuidanceRangeV1Env, make_v1_config

CASES = Path(__file__).resolve().parents[2] / "agents" / "cases" / "v1_test_200.json"
ACTIONS = {"fixed45": [0.25], "sequence": [0.3, -0.3, 0.6, 0.6, -0.1, 0.9, -0.5, 0.02, 0.0, -0.8]}
REFERENCE = {
    "fixed45": [
        ("ed60c0d01cedadaa", 371,
         24.228227267868345, 98369.58331454077, 146.6945680170024, 4.236066681245829),
        ("04221792bf591e1b", 363,
         26.329449827264114, 108312.10301059789, 130.08434052551226, 4.351223505004337),
        ("8ac6b9ddb0fb967c", 355,
         23.18585640532445, 92402.91603988412, 267.0904230306681, 4.51459281406511),
        ("bd68829d1665d59d", 360,
         34.27977849578241, 147462.78348987902, 289.6076763692584, 4.433407627614636),
        ("c9f87f6cd0de1eb8", 359,
         32.17887831956919, 137728.29665864987, 340.9572604949765, 4.358761211061234),
    ],
    "sequence": [
        ("319a89b0c7e29b82", 415,
         36.91094903870269, 168235.76756818785, 157.73966984516352, 3.2804276835060358),
        ("4e260647a0e2c77c", 405,
         52.60038351920905, 246174.7510740419, 150.0548025537879, 3.4805523777788276),
        ("d9fc05f67d442475", 393,
         29.457932126377667, 130465.71233806746, 285.7072669180226, 3.6776318774686607),
        ("9326d0796db760cf", 399,
         61.893740082188266, 292312.60871210514, 314.206832298089, 3.5591885245668458),
        ("fbad3bb52edf1330", 402,
         20.52018637213892, 85897.7953972426, 361.8858806576844, 3.53620902780248),
    ],
}  # fmt: skip


def _fly(env, case, actions):
    obs, _ = env.reset(options={"case": case})
    h = hashlib.sha256(obs.tobytes())
    i = 0
    while True:
        a = np.array([actions[i % len(actions)]], dtype=np.float32)
        obs, r, term, trunc, info = env.step(a)
        i += 1
        h.update(obs.tobytes())
        h.update(np.float64(r).tobytes())
        if term or trunc:
            break
    return (h.hexdigest()[:16], i, info["J"], info["deploy_miss_m"],
            info["nav_deploy_position_error_m"], info["peak_crew_load_g"])  # fmt: skip


@pytest.fixture(scope="module")
def cases():
    return read_case_file(CASES)[0][:5]


@pytest.mark.parametrize("policy", sorted(REFERENCE))
def test_episodes_are_bit_identical_to_the_reference(cases, policy):
    env = EntryGuidanceRangeV1Env(make_v1_config())
    got = [_fly(env, c, ACTIONS[policy]) for c in cases]
    ref = [tuple(r) for r in REFERENCE[policy]]
    bitwise = os.environ.get("ENTRY_GYM_BITWISE") == "1"
    if bitwise or all(g[1:] == r[1:] for g, r in zip(got, ref, strict=True)):
        assert got == ref
    else:  # another CPU: the same episodes to the last few bits
        for g, r in zip(got, ref, strict=True):
            assert g[1] == r[1]
            assert g[2:] == pytest.approx(r[2:], rel=1e-11, abs=0.0)


def test_pickled_and_copied_envs_keep_one_buffer_and_fly_the_same(cases):
    env = EntryGuidanceRangeV1Env(make_v1_config())
    ref = _fly(env, cases[1], ACTIONS["sequence"])
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        # every kernel array is a view of the clone's own buffer, not of the original's
        for name in ("_st", "_y", "_p", "_hist", "_view", "_events", "onboard_aero_table"):
            a = getattr(clone, name)
            assert np.shares_memory(a, clone._buf) and not np.shares_memory(a, env._buf)
        assert _fly(clone, cases[1], ACTIONS["sequence"]) == ref


def test_lazy_noise_rows_are_those_of_the_full_table(cases):
    from entry_gym.sim import navigation as nav

    env = EntryGuidanceRangeV1Env(make_v1_config())
    case = cases[0]
    env.reset(options={"case": case})
    n_reset = env._noise_rows
    assert 0 < n_reset < env._noise.shape[0]  # only the burn and coast (and a chunk) so far
    _fly(env, case, ACTIONS["fixed45"])
    n = env._noise_rows
    assert n > n_reset
    seed = case["navigation"]["noise_seed"]
    full = nav.noise_table(seed, (env._noise.shape[0] - 1) * 1.0)
    assert full.shape == env._noise.shape
    np.testing.assert_array_equal(env._noise[:n], full[:n])
