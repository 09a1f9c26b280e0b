"""A seeded mutator over the kitchen example's scene.json, and the harness that runs a mutant.

``mutant(seed, folder)`` writes one hostile or careless variant of the shipped kitchen
scene into ``folder``: the kitchen's own objects (one to three of them, so that a build
stays cheap), then one to three mutations drawn from :data:`MUTATIONS`: a value swapped
for an extreme or ill-typed one, a key dropped, repeated or invented, a list grown or
emptied, a path that escapes, broken text, or a broken mesh file beside it.

``run(scene, out)`` builds it through the CLI's own ``main`` (the rigid reconstructor,
one hull per part, in one process) and returns ``Outcome``: the exit code, the last
line of stderr, and what it left on disk. The contract the tests check: exit 0 with
files that load, or exit 3 with nothing written, never anything else.

    python tests/fuzz/mutate.py --count 4444 --start 0     # the long run, outside CI
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import random
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

KITCHEN = Path(__file__).resolve().parents[2] / "examples" / "kitchen"

# Values a careless or hostile user puts where another value belongs.
EXTREMES = [
    None, True, False, 0, -1, 1, 2, 0.5, -0.0, 1e-9, 1e-300, 1e9, 1e15, 1e39, 1e300, -1e300,
    2**63, -(2**63), 10**400, float("nan"), float("inf"), "", "yes", "false", "0.5", "auto",
    "\x00", "\ud800", "a" * 300, "cat\x07egory", "é漢字", [], {}, [1, 2], [[1, 2, 3, 4]],
    [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [[1, 0, 0], [0, 1, 0], [0, 0, -1]],
    [1e39, 0, 0], {"rotation": "x"},
]  # fmt: skip
PATHS = [
    "../escape.ply", "/etc/passwd", "meshes/missing.ply", "meshes", "meshes/fridge.PLY",
    "meshes/fridge.stl", "meshes//fridge.ply", "meshes/./fridge.ply", "meshes/../../x.ply",
    "C:\\meshes\\fridge.ply", "meshes/fridge.ply\x00.obj", "~/fridge.ply", "\ud800.ply",
]  # fmt: skip
IDS = ["", "a" * 65, "1abc", "has space", "dup", "..", "ok_id", "naïve", "a\nb"]


def _paths(node, where=()):
    """Every path (tuple of keys and indices) into a JSON tree, the root included."""
    yield where
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*where, key))
    elif isinstance(node, list):
        for k, value in enumerate(node):
            yield from _paths(value, (*where, k))


def _get(node, where):
    for key in where:
        node = node[key]
    return node


def _set(node, where, value):
    _get(node, where[:-1])[where[-1]] = value


def _replace(tree, rng):
    where = rng.choice(list(_paths(tree))[1:])
    last = where[-1]
    pool = PATHS if last in ("mesh", "mask", "image") else IDS if last == "id" else EXTREMES
    _set(tree, where, rng.choice(pool))


def _scale_number(tree, rng):
    numbers = [p for p in _paths(tree) if isinstance(_get(tree, p), (int, float))]
    numbers = [p for p in numbers if not isinstance(_get(tree, p), bool)]
    if numbers:
        where = rng.choice(numbers)
        factor = rng.choice([-1.0, 0.0, 1e-12, 1e-6, 1e3, 1e6, 1e12, 1e40])
        _set(tree, where, _get(tree, where) * factor)


def _drop_key(tree, rng):
    keyed = [p for p in _paths(tree) if p and isinstance(p[-1], str)]
    where = rng.choice(keyed)
    del _get(tree, where[:-1])[where[-1]]


def _add_key(tree, rng):
    dicts = [p for p in _paths(tree) if isinstance(_get(tree, p), dict)]
    key = rng.choice(["extra", "Mesh", "pose ", "physics", "__proto__", "id"])
    _get(tree, rng.choice(dicts))[key] = rng.choice(EXTREMES)


def _list_edit(tree, rng):
    lists = [p for p in _paths(tree) if isinstance(_get(tree, p), list)]
    if not lists:
        return
    seq = _get(tree, rng.choice(lists))
    choice = rng.randrange(3)
    if choice == 0 and seq:
        seq.append(json.loads(json.dumps(rng.choice(seq))))  # a duplicate (ids repeat)
    elif choice == 1 and seq:
        seq.pop(rng.randrange(len(seq)))
    else:
        seq.clear()


def _nest(tree, rng):
    where = rng.choice(list(_paths(tree))[1:])
    value = _get(tree, where)
    for _ in range(rng.choice([2, 40, 400])):
        value = [value]
    _set(tree, where, value)


def _plausible(tree, rng):
    """A change a user makes on purpose: another pose, size, density, base or category."""
    objects = tree.get("objects")
    objects = [o for o in objects if isinstance(o, dict)] if isinstance(objects, list) else []
    if not objects:
        return
    obj = rng.choice(objects)
    choice = rng.randrange(6)
    pose = obj.setdefault("pose", {}) if isinstance(obj.get("pose", {}), dict) else {}
    if choice == 0:
        q = [rng.gauss(0.0, 1.0) for _ in range(4)]
        pose["rotation"] = [v * rng.choice([1.0, 3.0]) for v in q]  # not always unit
    elif choice == 1:
        pose["scale"] = rng.choice([rng.uniform(0.05, 3.0), [rng.uniform(0.2, 2.0)] * 3])
    elif choice == 2:
        pose["translation"] = [rng.uniform(-50.0, 50.0) for _ in range(3)]
    elif choice == 3:
        obj["physics"] = {"density": rng.uniform(1.0, 1e5), "fixed_base": rng.random() < 0.5}
    elif choice == 4:
        obj["articulated"] = rng.choice([True, False, "auto"])
    else:
        obj["category"] = rng.choice(["Table", "Laptop", "Unknown", "é", None])


MUTATIONS = {
    "plausible": _plausible,
    "replace": _replace,
    "scale-number": _scale_number,
    "drop-key": _drop_key,
    "add-key": _add_key,
    "list-edit": _list_edit,
    "nest": _nest,
}


def _text_edit(text: str, rng) -> bytes:
    """Broken text: truncated, a repeated key, a BOM, bad bytes, or a byte flipped."""
    data = text.encode("utf-8", "surrogatepass")
    choice = rng.randrange(5)
    if choice == 0:
        return data[: rng.randrange(len(data))]
    if choice == 1:
        return data.replace(b'"name":', b'"name": "again", "name":', 1)
    if choice == 2:
        return b"\xef\xbb\xbf" + data
    if choice == 3:
        k = rng.randrange(len(data))
        return data[:k] + b"\xff\xfe" + data[k:]
    k = rng.randrange(len(data))
    return data[:k] + bytes([data[k] ^ (1 << rng.randrange(8))]) + data[k + 1 :]


def _broken_mesh(folder: Path, source: Path, name: str, rng) -> str:
    """A copy of ``source`` broken one way; returns its path relative to ``folder``."""
    mesh = trimesh.load(source, process=False, force="mesh")
    vertices, faces = np.array(mesh.vertices), np.array(mesh.faces)
    choice = rng.randrange(7)
    target = folder / f"{name}.ply"
    if choice == 0:
        faces[rng.randrange(len(faces)), rng.randrange(3)] = len(vertices) + 99
    elif choice == 1:
        faces[rng.randrange(len(faces)), rng.randrange(3)] = -1
    elif choice == 2:
        vertices[rng.randrange(len(vertices))] = np.nan
    elif choice == 3:
        faces = faces[:0]
    elif choice == 4:
        vertices[:] = vertices[0]
    elif choice == 5:
        data = source.read_bytes()
        target.write_bytes(data[: rng.randrange(len(data))])
        return target.name
    else:
        target = folder / f"{name}.obj"
        target.write_bytes(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 400))))
        return target.name
    if choice in (0, 1):  # trimesh would refuse to write these: write the PLY by hand
        lines = ["ply", "format ascii 1.0", f"element vertex {len(vertices)}"]
        lines += ["property float x", "property float y", "property float z"]
        lines += [f"element face {len(faces)}", "property list uchar int vertex_indices"]
        lines += ["end_header"]
        lines += [" ".join(map(repr, map(float, v))) for v in vertices]
        lines += ["3 " + " ".join(map(str, f)) for f in faces]
        target.write_text("\n".join(lines) + "\n")
    else:
        trimesh.Trimesh(vertices, faces, process=False).export(target)
    return target.name


def mutant(seed: int, folder: Path) -> tuple[Path, list[str]]:
    """Write mutant ``seed`` into ``folder`` (which holds a copy of the kitchen's meshes/);
    returns the scene file and the names of the mutations applied."""
    rng = random.Random(seed)
    scene = json.loads((KITCHEN / "scene.json").read_text())
    scene["objects"] = rng.sample(scene["objects"], rng.randint(1, 3))
    for obj in scene["objects"]:
        obj.pop("mask", None)
    scene.pop("image", None)
    applied = []
    for _ in range(rng.randint(1, 3)):
        name = "plausible" if rng.random() < 0.4 else rng.choice([*MUTATIONS, "mesh", "text"])
        applied.append(name)
        if name == "mesh":
            objects = scene.get("objects")
            obj = rng.choice(objects) if isinstance(objects, list) and objects else None
            if isinstance(obj, dict) and isinstance(obj.get("mesh"), str):
                source = KITCHEN / obj["mesh"] if "/" in obj["mesh"] else KITCHEN / "meshes/x"
                if source.is_file():
                    obj["mesh"] = _broken_mesh(folder, source, f"broken_{seed}", rng)
        elif name != "text":
            MUTATIONS[name](scene, rng)
    text = json.dumps(scene, indent=1, ensure_ascii=rng.random() < 0.5, allow_nan=True)
    path = folder / f"scene_{seed}.json"
    data = text.encode("utf-8", "surrogatepass")
    path.write_bytes(_text_edit(text, rng) if "text" in applied else data)
    return path, applied


def corpus_folder() -> Path:
    """A fresh folder holding a copy of the kitchen's meshes, for :func:`mutant`."""
    folder = Path(tempfile.mkdtemp(prefix="scenekit-fuzz-"))
    shutil.copytree(KITCHEN / "meshes", folder / "meshes")
    return folder


@dataclass
class Outcome:
    code: int
    message: str
    written: list[str]  # what the build left in out's parent besides out itself


def run(scene: Path, out: Path) -> Outcome:
    """Build ``scene`` into ``out`` through the CLI; ``out``'s parent must hold nothing else."""
    from scenekit.cli import main

    err = io.StringIO()
    argv = ["build", str(scene), "-o", str(out), "--reconstructor", "rigid"]
    argv += ["--no-collision-decomposition", "--workers", "1"]  # no process pool per mutant
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as e:  # argparse's own exits
            code = e.code if isinstance(e.code, int) else 1
    lines = err.getvalue().strip().splitlines()
    written = sorted(p.name for p in out.parent.iterdir() if p != out)
    return Outcome(code, lines[-1] if lines else "", written)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--count", type=int, default=4444)
    p.add_argument("--start", type=int, default=0)
    args = p.parse_args()
    folder = corpus_folder()
    bad = 0
    for seed in range(args.start, args.start + args.count):
        scene, applied = mutant(seed, folder)
        out_parent = Path(tempfile.mkdtemp(prefix="out-", dir=folder))
        outcome = run(scene, out_parent / "out")
        ok = (outcome.code == 0 and (out_parent / "out" / "scene.usda").is_file()) or (
            outcome.code == 3 and not (out_parent / "out").exists()
        )
        if not ok or outcome.written:
            bad += 1
            print(f"seed {seed} {applied}: exit {outcome.code} {outcome.message}", flush=True)
        shutil.rmtree(out_parent)
    print(f"{args.count} mutants, {bad} broke the contract")
    shutil.rmtree(folder)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
