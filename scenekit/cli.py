"""``scenekit``: the command line.

    scenekit build scene.json -o out/            # -> out/scene.usda, objects/, report.json
    scenekit build a/scene.json b/scene.json -o out/ --workers 2   # -> out/a/, out/b/
    scenekit build --cluster tcp://HOST:8786 scenes/*/scene.json -o out/
    scenekit validate out/scene.usda             # validators, physics parse, Newton, per object
                                                 # (or the build folder, out/)
    scenekit info out/                           # a summary of a build
    scenekit render out/ --states 6              # out/previews/<id>.png
    scenekit view out/ --port 8080               # a web page with a slider per joint
    scenekit schema                              # the JSON Schema of scene.json
    scenekit import sam3d DIR -o scene.json      # from SAM 3D Objects' outputs (save_sam3d)
    scenekit import midi output.glb -o scene.json --room-height 2.7 --labels fridge,table
    scenekit export-example cabinet -o out/      # a shipped object as USD + URDF + MJCF

Exit codes:

    0  done (build: every object as asked; validate: every object passes)
    1  unexpected error (a bug: please report it with the traceback from -v)
    2  bad command line (or, for view, its [view] extra is not installed)
    3  bad input: the scene (or an importer's folder) is invalid, or -o would lose files
       that are not scenekit's (an existing folder that is not a build: --force); nothing
       was written
    4  build finished, but some objects failed to reconstruct and were exported
       rigid (see report.json); --allow-partial turns this into 0
    5  validate: some object failed a check, or the stage is empty or does not load
  130  interrupted (SIGINT, Ctrl-C); nothing was published
  143  terminated (SIGTERM); nothing was published

Output folders: build and export-example write a new, empty or earlier-built -o folder;
they never delete a file they did not write (see scenekit.output).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INPUT, EXIT_PARTIAL, EXIT_INVALID = 0, 1, 2, 3, 4, 5

EXAMPLES = ("cabinet", "laptop", "door_with_handle")

FORCE_HELP = (
    "write into an -o folder that exists and is not a scenekit build "
    "(only the files scenekit writes are replaced; nothing else is deleted)"
)


def _console():
    from rich.console import Console

    return Console(stderr=True)


def _one_line(e: BaseException) -> str:
    """``e``'s message on one line (a message may quote a file's text or a traceback's)."""
    return " ".join(str(e).split())


# -- build ---------------------------------------------------------------------------------------


def _options(args):
    from assetio.collision import CollisionConfig
    from objectrec.registry import parse_options

    from .pipeline import BUILD_COLLISION, BuildOptions

    formats = tuple(f.strip() for f in args.format.split(",") if f.strip())
    return BuildOptions(
        formats=formats,
        collision=CollisionConfig(method="hull")
        if args.no_collision_decomposition
        else BUILD_COLLISION,
        reconstructor=args.reconstructor,
        device=args.device,
        reconstructor_options=parse_options(args.option),
        previews=args.previews,
        workers=args.workers,
    )


def _build_one(args, options) -> int:
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from assetio.scene import load_scene

    from .pipeline import STAGES, build_scene

    scene = load_scene(args.scenes[0])
    with Progress(
        TextColumn("[bold]{task.description:<36}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        console=_console(),
        transient=not sys.stderr.isatty(),
    ) as bar:
        task = bar.add_task(scene.name, total=len(scene.objects) * len(STAGES))

        def progress(object_id: str, stage: str) -> None:
            bar.update(task, advance=1, description=f"{object_id}: {stage}")

        report = build_scene(scene, args.out, options=options, progress=progress, force=args.force)
        bar.update(task, completed=len(scene.objects) * len(STAGES), description=scene.name)
    _summary(report)
    if not report.ok and not args.allow_partial:
        print(
            f"scenekit build: {len(report.failed)} object(s) failed to reconstruct and were "
            f"exported rigid: {', '.join(report.failed)} (see {args.out}/report.json; "
            "--allow-partial accepts this)",
            file=sys.stderr,
        )
        return EXIT_PARTIAL
    return EXIT_OK


def _build_many(args, options) -> int:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from .batch import build_scenes

    executor, client = None, None
    if args.cluster:
        from distributed import Client

        client = Client(args.cluster)
        executor = client.get_executor()
    try:
        with Progress(
            TextColumn("[bold]scenes"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=_console(),
        ) as bar:
            task = bar.add_task("scenes", total=len(args.scenes))
            results = build_scenes(
                args.scenes,
                out_dir=args.out,
                executor=executor,
                workers=args.workers,
                options=options,
                on_done=lambda _r: bar.advance(task),
                force=args.force,
            )
    finally:
        if client is not None:
            client.close()
    code = EXIT_OK
    for r in results:
        if r.report is None:
            print(f"{r.scene}: not built: {r.error}", file=sys.stderr)
            code = max(code, EXIT_INPUT)
        elif not r.report.ok:
            print(f"{r.scene}: failed objects {r.report.failed}", file=sys.stderr)
            if not args.allow_partial:
                code = max(code, EXIT_PARTIAL)
        else:
            print(f"{r.scene}: {r.out}")
    return code


def _summary(report) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"{report.scene} ({report.reconstructor}, {report.seconds:.1f} s)")
    for col in ("object", "status", "parts", "joints", "seconds", "notes"):
        table.add_column(col)
    for o in report.objects:
        movable = [j["type"] for j in o.joints if j["type"] != "fixed"]
        table.add_row(
            o.id,
            o.status,
            str(len(o.parts)),
            ", ".join(movable) or "-",
            f"{sum(o.timings.values()):.2f}",
            "; ".join(([o.error] if o.error else []) + o.warnings),
        )
    Console().print(table)


def _cmd_build(args) -> int:
    from assetio.errors import SceneError
    from objectrec.registry import RegistryError, check_device

    try:
        options = _options(args)
        check_device(options.device)  # before any work, and before a cluster is asked
    except ValueError as e:
        print(f"scenekit build: {e}", file=sys.stderr)
        return EXIT_USAGE
    try:
        if len(args.scenes) == 1 and not args.cluster:
            return _build_one(args, options)
        return _build_many(args, options)
    except SceneError as e:
        print(f"scenekit build: {_one_line(e)}", file=sys.stderr)
        return EXIT_INPUT
    except RegistryError as e:  # the reconstructor's name or its options
        print(f"scenekit build: {e}", file=sys.stderr)
        return EXIT_USAGE


# -- validate, info, schema ------------------------------------------------------------------------


def _cmd_validate(args) -> int:
    from rich.console import Console
    from rich.table import Table

    from .validate import validate_stage

    try:
        verdict = validate_stage(args.stage, seconds=args.seconds)
    except (FileNotFoundError, ValueError) as e:
        print(f"scenekit validate: {e}", file=sys.stderr)
        return EXIT_INPUT
    mark = {True: "ok", False: "FAIL", None: "-"}  # None: not run
    table = Table(title=str(args.stage))
    for col in ("object", "usd", "physics", "newton", "mujoco", "verdict", "notes"):
        table.add_column(col)
    for v in verdict.objects:
        marks = [mark[v.checks.get(c)] for c in ("usd", "physics", "newton", "mujoco")]
        status = "pass" if v.ok else "FAIL" if v.failed else "-"
        table.add_row(v.id, *marks, status, "; ".join(v.notes[:3]))
    if verdict.objects:
        Console().print(table)
    for problem in verdict.problems:  # the stage as a whole, once
        print(f"scenekit validate: {verdict.path}: {problem}", file=sys.stderr)
    return EXIT_OK if verdict.ok else EXIT_INVALID


def _cmd_info(args) -> int:
    path = Path(args.out) / "report.json"
    if not path.is_file():
        print(
            f"scenekit info: {path} does not exist (not a scenekit build folder)", file=sys.stderr
        )
        return EXIT_INPUT
    from rich.console import Console
    from rich.table import Table

    report = json.loads(path.read_text())
    table = Table(
        title=f"{report['scene']}: {len(report['objects'])} objects, {report['seconds']:.1f} s"
    )
    for col in ("object", "category", "status", "parts", "joints (world frame)"):
        table.add_column(col)
    for o in report["objects"]:
        joints = [
            f"{j['name']} {j['type']} axis ({', '.join(f'{a:+.2f}' for a in j['axis'])})"
            for j in o["joints"]
            if j["type"] != "fixed"
        ]
        table.add_row(
            o["id"],
            o["category"] or "-",
            o["status"],
            str(len(o["parts"])),
            "\n".join(joints) or "-",
        )
    Console().print(table)
    return EXIT_OK


def _cmd_render(args) -> int:
    from .render import render_build

    if not (args.out / "report.json").is_file():
        print(f"scenekit render: {args.out} is not a scenekit build folder", file=sys.stderr)
        return EXIT_INPUT
    try:
        paths = render_build(args.out, args.object, states=args.states, size=args.size)
    except (KeyError, ValueError) as e:
        print(f"scenekit render: {e}", file=sys.stderr)
        return EXIT_USAGE
    for p in paths:
        print(p)
    return EXIT_OK


def _cmd_view(args) -> int:
    import ipaddress
    import time

    from .viewer import SceneViewer

    if not (args.out / "report.json").is_file():
        print(f"scenekit view: {args.out} is not a scenekit build folder", file=sys.stderr)
        return EXIT_INPUT
    try:
        loopback = args.host == "localhost" or ipaddress.ip_address(args.host).is_loopback
    except ValueError:
        loopback = False
    if not loopback:
        print(
            f"scenekit view: warning: --host {args.host} serves the build to other machines "
            "on the network, unauthenticated (127.0.0.1 keeps it to this one)",
            file=sys.stderr,
        )
    try:
        viewer = SceneViewer(args.out, host=args.host, port=args.port)
    except ModuleNotFoundError as e:
        print(
            f"scenekit view: needs {e.name}, which is not installed: pip install 'scenekit[view]'",
            file=sys.stderr,
        )
        return EXIT_USAGE
    except OSError as e:
        print(f"scenekit view: {e}", file=sys.stderr)
        return EXIT_USAGE
    except (ValueError, KeyError) as e:
        print(f"scenekit view: {args.out} is not a valid build: {e}", file=sys.stderr)
        return EXIT_INPUT
    print(f"scenekit view: http://{args.host}:{viewer.port} (Ctrl-C stops)", flush=True)
    try:
        while True:
            time.sleep(3600)
    finally:
        viewer.close()


def _cmd_schema(args) -> int:
    from assetio.scene import json_schema

    text = json.dumps(json_schema(), indent=2) + "\n"
    if args.out:
        Path(args.out).write_text(text)
    else:
        sys.stdout.write(text)
    return EXIT_OK


# -- import ---------------------------------------------------------------------------------------


_SAM3D_ONLY = ("posed", "up")
_MIDI_ONLY = ("scale", "room_height", "reference", "labels")


def _numbers(text: str, n: int, flag: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != n:
        raise ValueError(f"{flag}: expected {n} comma-separated numbers, got {text!r}")
    return values


def _cmd_import(args) -> int:
    from assetio.errors import SceneError
    from assetio.importers import import_midi, import_sam3d

    other = _MIDI_ONLY if args.source == "sam3d" else _SAM3D_ONLY
    wrong = [k for k in other if getattr(args, k) not in (None, False)]
    try:
        if wrong:
            flag = "--" + wrong[0].replace("_", "-")
            raise ValueError(f"{flag} is not an option of the {args.source} importer")
        if args.source == "sam3d":
            up = _numbers(args.up, 3, "--up") if args.up else None
            path = import_sam3d(args.input, args.out, posed=args.posed, up=up)
        else:
            reference = None
            if args.reference:
                key, sep, size = args.reference.partition("=")
                if not sep:
                    raise ValueError(f"--reference: expected OBJECT=METRES, got {args.reference!r}")
                reference = (key, _numbers(size, 1, "--reference")[0])
            labels = [v.strip() for v in args.labels.split(",")] if args.labels else None
            path = import_midi(
                args.input,
                args.out,
                scale=args.scale,
                room_height=args.room_height,
                reference=reference,
                labels=labels,
            )
    except SceneError as e:  # a ValueError too: first
        print(f"scenekit import {args.source}: {e}", file=sys.stderr)
        return EXIT_INPUT
    except ValueError as e:
        print(f"scenekit import {args.source}: {e}", file=sys.stderr)
        return EXIT_USAGE
    print(path)
    return EXIT_OK


# -- export-example -------------------------------------------------------------------------------


def _export_example(name: str, out: Path, decompose: bool, force: bool) -> list[Path]:
    from assetio import examples, write_mjcf, write_urdf, write_usd
    from assetio.collision import CollisionConfig, with_collision

    from .output import GENERATOR, MANIFEST, check_output, staged_output
    from .pipeline import BUILD_COLLISION

    check_output(out, force=force)
    collision = BUILD_COLLISION if decompose else CollisionConfig(method="hull")  # as a build's
    obj = with_collision(getattr(examples, name)(), collision)
    with staged_output(out, force=force) as tmp:
        files = [
            write_usd(obj, tmp / f"{name}.usda"),
            write_urdf(obj, tmp / "urdf" / f"{name}.urdf"),
            write_mjcf(obj, tmp / "mjcf" / f"{name}.xml"),
        ]
        every = sorted(str(p.relative_to(tmp)) for p in tmp.rglob("*") if p.is_file())
        manifest = {"generator": GENERATOR, "example": name, "files": every}
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
    return [out / f.relative_to(tmp) for f in files]


def _cmd_export_example(args) -> int:
    from assetio.errors import SceneError

    try:
        files = _export_example(
            args.name, args.out, not args.no_collision_decomposition, args.force
        )
    except SceneError as e:
        print(f"scenekit export-example: {e}", file=sys.stderr)
        return EXIT_INPUT
    except OSError as e:
        print(f"scenekit export-example: {e}", file=sys.stderr)
        return EXIT_ERROR
    for f in files:
        print(f)
    return EXIT_OK


# -- the parser -----------------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="scenekit",
        description="Make a static scene reconstruction operable in a simulator.",
        epilog=__doc__[__doc__.index("Exit codes") :],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress and tracebacks")
    sub = parser.add_subparsers(dest="command", required=True)

    b = sub.add_parser("build", help="build scene(s) into simulator-ready files")
    b.add_argument("scenes", nargs="+", help="scene.json file(s)")
    b.add_argument("-o", "--out", required=True, help="output folder (one per scene for many)")
    b.add_argument("--force", action="store_true", help=FORCE_HELP)
    b.add_argument(
        "--workers",
        type=int,
        default=None,
        help="threads for the objects of one scene, processes for the scenes of many "
        "(default: every core)",
    )
    b.add_argument("--cluster", help="a Dask scheduler address, e.g. tcp://10.0.0.5:8786")
    b.add_argument(
        "--device", choices=("cpu", "cuda"), default="cpu", help="where the network runs"
    )
    b.add_argument(
        "-O",
        "--option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a reconstructor option, e.g. -O confidence=0.4 (repeatable; VALUE read as JSON "
        "when it parses), as objectrec eval takes",
    )
    b.add_argument("--format", default="usd,urdf,mjcf", help="any of usd,urdf,mjcf")
    b.add_argument(
        "--reconstructor", default="auto", help="auto (the network if installed), rigid, ..."
    )
    b.add_argument("--no-collision-decomposition", action="store_true", help="one hull per part")
    b.add_argument(
        "--allow-partial", action="store_true", help="exit 0 even if some objects failed"
    )
    b.add_argument("--previews", action="store_true", help="also render previews/<id>.png")
    b.set_defaults(run=_cmd_build)

    v = sub.add_parser("validate", help="check a built stage: USD validators, Newton, MuJoCo")
    v.add_argument("stage", type=Path, help="a built scene.usda, or its build folder")
    v.add_argument("--seconds", type=float, default=2.0, help="simulated time per run")
    v.set_defaults(run=_cmd_validate)

    r = sub.add_parser("render", help="render each object at several states (PNG)")
    r.add_argument("out", type=Path, help="a build folder")
    r.add_argument("--object", help="only this object id")
    r.add_argument("--states", type=int, default=6)
    r.add_argument("--size", type=int, default=240, help="pixels per state")
    r.set_defaults(run=_cmd_render)

    w = sub.add_parser("view", help="a web page with a slider per joint (viser)")
    w.add_argument("out", type=Path, help="a build folder")
    w.add_argument("--host", default="127.0.0.1")
    w.add_argument("--port", type=int, default=8080)
    w.set_defaults(run=_cmd_view)

    i = sub.add_parser("info", help="summarise a build folder")
    i.add_argument("out", type=Path)
    i.set_defaults(run=_cmd_info)

    s = sub.add_parser("schema", help="print the JSON Schema of scene.json")
    s.add_argument("-o", "--out", type=Path)
    s.set_defaults(run=_cmd_schema)

    im = sub.add_parser("import", help="make a scene.json from an upstream tool's output")
    im.add_argument("source", choices=("sam3d", "midi"))
    im.add_argument("input", type=Path, help="sam3d: its output folder; midi: its GLB")
    im.add_argument("-o", "--out", type=Path, required=True, help="the scene.json to write")
    im.add_argument(
        "--posed", action="store_true", help="sam3d: the GLBs are already in the camera frame"
    )
    im.add_argument(
        "--up",
        metavar="X,Y,Z",
        help="sam3d: the world's up in the camera frame (+X left, +Y up, +Z forward); "
        "default: the floor of pointmap.npz, else a level camera",
    )
    metric = im.add_mutually_exclusive_group()
    metric.add_argument("--scale", type=float, help="midi: metres per unit of the GLB")
    metric.add_argument(
        "--room-height",
        type=float,
        metavar="METRES",
        help="midi: the scene, floor to top, is this tall",
    )
    metric.add_argument(
        "--reference", metavar="OBJECT=METRES", help="midi: this object (id or index) is this tall"
    )
    im.add_argument(
        "--labels", metavar="A,B,...", help="midi: each mesh's category, in the GLB's order"
    )
    im.set_defaults(run=_cmd_import)

    ex = sub.add_parser("export-example", help="export a shipped example object")
    ex.add_argument("name", choices=EXAMPLES)
    ex.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    ex.add_argument("--force", action="store_true", help=FORCE_HELP)
    ex.add_argument("--no-collision-decomposition", action="store_true", help="one hull per link")
    ex.set_defaults(run=_cmd_export_example)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    from .output import Interrupted, interrupt_signals

    try:
        with interrupt_signals():
            return args.run(args)
    except Interrupted as e:
        print(f"scenekit {args.command}: {e}: nothing was written", file=sys.stderr)
        return 128 + e.signum  # 130 for SIGINT, 143 for SIGTERM
    except KeyboardInterrupt:
        return 130
    except Exception as e:
        if args.verbose:
            raise
        print(
            f"scenekit {args.command}: internal error, a bug in scenekit: "
            f"{type(e).__name__}: {_one_line(e)} (please report it as a scenekit issue, "
            "with the command and its output run again with -v)",
            file=sys.stderr,
        )
        return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
