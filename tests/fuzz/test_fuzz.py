"""The fuzz corpus: 2,000 seeded mutants of the kitchen's scene.json through ``scenekit build``.

The contract (issue #27): a mutant either builds (exit 0) into files that load, the USD
stage in usd-core and in Newton, every MJCF in MuJoCo, or is refused (exit 3) with a
message naming the scene file and nothing written; never exit 1, never a traceback,
never a stray file beside the output. ``cases/`` keeps the hand-made bad inputs of
issue #27 as fixtures, each with the exit code it must give. The long run, outside CI:
``python tests/fuzz/mutate.py --count 4444``.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("fuzz_mutate", HERE / "mutate.py")
mutate = importlib.util.module_from_spec(_spec)
sys.modules["fuzz_mutate"] = mutate
_spec.loader.exec_module(mutate)

CHUNK = 200
MUTANTS = 2000
NEWTON_EVERY = 10  # every tenth build that succeeds also loads in Newton


@pytest.fixture(scope="module")
def corpus():
    folder = mutate.corpus_folder()
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


def _loads(out: Path, newton: bool) -> None:
    import mujoco
    from pxr import Usd, UsdPhysics

    stage = Usd.Stage.Open(str(out / "scene.usda"))
    bodies = [p for p in stage.Traverse() if p.HasAPI(UsdPhysics.RigidBodyAPI)]
    assert bodies, "a stage with no rigid body"
    for xml in sorted(out.glob("objects/*/mjcf/*.xml")):
        model = mujoco.MjModel.from_xml_path(str(xml))
        data = mujoco.MjData(model)
        mujoco.mj_step(model, data, 10)
        assert np.isfinite(data.qpos).all(), f"{xml.name}: non-finite state after 10 steps"
    if newton:
        from assetio.sim import load_newton

        load_newton(out / "scene.usda")


def _check(scene: Path, out_parent: Path, newton: bool) -> str | None:
    """What is wrong with building ``scene``, or None."""
    out = out_parent / "out"
    outcome = mutate.run(scene, out)
    if outcome.written:
        return f"left {outcome.written} beside the output"
    if outcome.code == 3:
        if out.exists():
            return "exit 3, but the output folder was written"
        if scene.name not in outcome.message:
            return f"exit 3 with a message that does not name the file: {outcome.message!r}"
        return None
    if outcome.code != 0:
        return f"exit {outcome.code}: {outcome.message}"
    try:
        _loads(out, newton)
    except Exception as e:  # the output is broken: report it, whatever the loader raised
        return f"exit 0, but the output does not load: {type(e).__name__}: {e}"
    return None


@pytest.mark.slow
@pytest.mark.sim
@pytest.mark.parametrize("start", range(0, MUTANTS, CHUNK))
def test_mutants_build_or_are_refused(corpus, tmp_path, start):
    failures, built = [], 0
    for seed in range(start, start + CHUNK):
        scene, applied = mutate.mutant(seed, corpus)
        out_parent = tmp_path / f"m{seed}"
        out_parent.mkdir()
        problem = _check(scene, out_parent, newton=False)
        if problem is None and (out_parent / "out").exists():
            built += 1
            if built % NEWTON_EVERY == 1:
                problem = _check_newton(out_parent / "out")
        if problem:
            failures.append(f"seed {seed} {applied}: {problem}")
        shutil.rmtree(out_parent)
    assert not failures, "\n".join(failures)
    assert built > CHUNK // 20, f"{built} of {CHUNK} mutants built: the corpus tests refusal only"


def _check_newton(out: Path) -> str | None:
    try:
        _loads(out, newton=True)
    except Exception as e:
        return f"exit 0, but Newton does not load it: {type(e).__name__}: {e}"
    return None


CASES = sorted((HERE / "cases").glob("*.json"))


@pytest.mark.parametrize("case", CASES, ids=[c.stem for c in CASES])
def test_known_cases(tmp_path, case):
    """The bad inputs issue #27 found (and one good one), each with the exit it must give:
    ``{"scene": text, "files": {name: text}, "exit": code}``."""
    spec = json.loads(case.read_text())
    folder = tmp_path / "scene"
    folder.mkdir()
    scene = folder / "scene.json"
    scene.write_bytes(spec["scene"].encode("utf-8", "surrogatepass"))
    for name, text in spec["files"].items():
        (folder / name).write_text(text)
    (tmp_path / "built").mkdir()
    problem = _check(scene, tmp_path / "built", newton=False)
    assert problem is None, problem
    assert (tmp_path / "built" / "out").exists() == (spec["exit"] == 0)
