"""The ``harness`` command line.

The only module that sees every package. Heavy imports (SAPIEN, torch)
happen inside the commands, so ``harness --help`` is instant. Errors a user
can cause end in one message and exit code 2, never a traceback.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console
from rich.table import Table

from harness.errors import UserError

__all__ = ["app", "main", "UserError"]

console = Console(stderr=True)
app = typer.Typer(no_args_is_help=True, add_completion=False, help="Active-vision PTZ experiment harness.")
scenes_app = typer.Typer(no_args_is_help=True, help="The simulated world: preview and benchmark.")
detectors_app = typer.Typer(no_args_is_help=True, help="Detector registry: data set, training, export, benchmark.")
app.add_typer(scenes_app, name="scenes")
app.add_typer(detectors_app, name="detectors")


def _print_figures(title: str, rows: list[tuple[str, float]], unit: str = "ms") -> None:
    table = Table(title=title)
    table.add_column("case")
    table.add_column(unit, justify="right")
    for name, value in rows:
        table.add_row(name, f"{value:.2f}")
    Console().print(table)


# --- doctor ----------------------------------------------------------------------
@app.command()
def doctor() -> None:
    """Print the rendering device SAPIEN finds and the versions of key packages."""
    import importlib.metadata as md
    import os
    import platform

    out = Console()
    out.print(f"[bold]python[/] {platform.python_version()} on {platform.platform()}")
    for pkg in ("sapien", "torch", "torchvision", "ultralytics", "onnxruntime", "stable-baselines3", "gymnasium", "rerun-sdk", "mcap"):
        try:
            out.print(f"  {pkg:18s} {md.version(pkg)}")
        except md.PackageNotFoundError:
            out.print(f"  {pkg:18s} [red]not installed[/]")
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp/xdg-runtime")
    os.makedirs(os.environ["XDG_RUNTIME_DIR"], exist_ok=True)
    try:
        import sapien

        sapien.Scene()  # fails without a usable Vulkan device
        summary = sapien.render.get_device_summary()
        out.print("[bold green]SAPIEN rendering device[/]")
        out.print(summary.strip())
    except Exception as e:  # noqa: BLE001 - reported, with the fix
        raise UserError(
            f"SAPIEN found no rendering device ({e}). Without a GPU it needs Mesa's lavapipe >= 24.3 "
            "(Debian 12: `apt-get install -t bookworm-backports mesa-vulkan-drivers libvulkan1`; "
            "the README's set-up does this as root). With an NVIDIA GPU, check `nvidia-smi`."
        ) from e
    gpu = "nvidia" in summary.lower()
    out.print(f"  renders on: [bold]{'the NVIDIA GPU' if gpu else 'the CPU (lavapipe)'}[/]")
    from detectors.base import resolve_device

    out.print(
        f"[bold]detectors[/] run on: ONNX models [bold]{resolve_device('auto', 'onnx')}[/], "
        f"PyTorch models [bold]{resolve_device('auto', 'torch')}[/] (chosen automatically; `device=` overrides)"
    )


# --- scenes ----------------------------------------------------------------------
@scenes_app.command("preview")
def scenes_preview(
    out: Path = typer.Option(Path("results/preview.jpg"), help="image to write (PNG or JPEG)"),
    width: int = typer.Option(320, help="tile width"),
    height: int = typer.Option(240, help="tile height"),
) -> None:
    """Write a labelled contact sheet: times of day x weather, every vehicle and decoy, a zoom series."""
    from scenes.preview import contact_sheet

    path = contact_sheet(out, width=width, height=height)
    Console().print(f"wrote {path}")


@scenes_app.command("conditions")
def scenes_conditions(out: Path = typer.Option(Path("results/world_after.jpg"), help="image to write (PNG or JPEG)")) -> None:
    """Four views under clear, overcast, night, fog and snow: the README's before/after sheet."""
    from scenes.preview import condition_sheet

    Console().print(f"wrote {condition_sheet(out)}")


@scenes_app.command("bench")
def scenes_bench(frames: int = typer.Option(40, help="frames per case")) -> None:
    """Print ms per frame (320x240 and 640x480; day, night, fog) and ms per PTZ step."""
    from scenes.preview import benchmark

    _print_figures("world rendering", benchmark(frames))


# --- detectors -------------------------------------------------------------------------
@detectors_app.command("dataset")
def detectors_dataset(
    out: Path = typer.Option(Path("runs/datasets/synth"), help="folder to write (replaced when done)"),
    train: int = typer.Option(2000, min=1, help="training images"),
    val: int = typer.Option(300, min=1, help="validation images"),
    seed: int = typer.Option(0, min=0, help="seed of every scenario"),
    width: int = typer.Option(320), height: int = typer.Option(240),
    background: float = typer.Option(0.15, min=0.0, max=1.0, help="share of views that look away from every target"),
    decoy_beside: float = typer.Option(
        0.0, min=0.0, max=1.0, help="share of parked-target views with a decoy beside the vehicle on its road, both in view"
    ),
    through_trees: float = typer.Option(
        0.0, min=0.0, max=1.0, help="share of near- and medium-road target views with the vehicle placed where a roadside tree crosses it"
    ),
    zoom_max: float = typer.Option(6.0, min=1.0, help="largest zoom drawn (the env's camera reaches 10)"),
    hard_negatives_of: str = typer.Option(
        "", help="a detector entry (e.g. frcnn-onnx): add the background-only views it puts a vehicle box on to the "
        "training split, unlabelled (hard-negative mining)"
    ),
    hard_negatives_weights: Optional[Path] = typer.Option(None, help="weights for --hard-negatives-of (default: the entry's own)"),
    hard_negative_views: int = typer.Option(3000, min=1, help="background-only views to mine from"),
    hard_negative_score: float = typer.Option(0.3, min=0.0, max=1.0, help="keep a view whose surest vehicle box scores this or more"),
) -> None:
    """Render a labelled data set (YOLO txt + COCO json) from the simulated world."""
    from detectors.dataset import DatasetConfig, render_dataset

    path = render_dataset(DatasetConfig(out=str(out), train=train, val=val, seed=seed, width=width, height=height,
                                        background_prob=background, decoy_beside_prob=decoy_beside,
                                        through_trees_prob=through_trees,
                                        zoom_max=zoom_max, hard_negatives_of=hard_negatives_of,
                                        hard_negatives_weights=str(hard_negatives_weights or ""),
                                        hard_negative_views=hard_negative_views, hard_negative_score=hard_negative_score),
                          command="harness " + " ".join(sys.argv[1:]))
    counts = json.loads((path.parent / "dataset.json").read_text())["counts"]
    mined = f", {counts['hard_negatives']} of them mined hard negatives" if "hard_negatives" in counts else ""
    Console().print(f"wrote {path}: {counts['images']} images{mined}")


@detectors_app.command("merge")
def detectors_merge(
    sources: list[Path] = typer.Argument(..., help="two or more rendered data sets"),
    out: Path = typer.Option(..., help="folder to write (replaced when done; not one of the sources)"),
) -> None:
    """Join rendered data sets into one (hard links where possible), e.g. a new set and the hard negatives of an old one."""
    from detectors.dataset import merge_datasets

    path = merge_datasets(sources, out, command="harness " + " ".join(sys.argv[1:]))
    counts = json.loads((path.parent / "dataset.json").read_text())["counts"]
    Console().print(f"wrote {path}: {counts['images']} images from {len(sources)} data sets")


#: the detectors the project trains and ships weights for, as the env runs them (ONNX Runtime)
_SHIPPED_DETECTORS = ("yolov8n-onnx", "ssdlite-onnx", "frcnn-onnx", "yolox-nano-onnx")


@detectors_app.command("curves")
def detectors_curves(
    out: Optional[Path] = typer.Option(None, help="PNG to write (default: detectors/weights/confidence_vs_height.png, "
                                       "or runs/curves/confidence_by_condition.png with --conditions)"),
    conditions: bool = typer.Option(False, help="render views per lighting and weather condition and plot a curve for each"),
    detector: Optional[list[str]] = typer.Option(None, help="with --conditions: detectors to measure (default: every shipped one)"),
    n: int = typer.Option(40, min=1, help="with --conditions: views per condition"),
    seed: int = typer.Option(0, min=0),
) -> None:
    """Plot confidence against vehicle height: every shipped detector from its card, or per condition (--conditions)."""
    from detectors.evaluate import plot_shipped_curves
    from detectors.registry import WEIGHTS_DIR, make_detector

    if not conditions:
        try:
            path = plot_shipped_curves(WEIGHTS_DIR, out)
        except ValueError as e:
            raise UserError(str(e)) from e
        Console().print(f"wrote {path}")
        return
    from detectors.curves import background_false_positives, condition_curves, plot_condition_curves

    names = detector or list(_SHIPPED_DETECTORS)
    from scenes.world import World

    dets = {name: make_detector(name) for name in names}
    world = World()  # one SAPIEN scene for both measurements
    curves = condition_curves(dets, n=n, seed=seed, world=world)
    out = out or Path("runs/curves/confidence_by_condition.png")
    background = background_false_positives(dets, n=5 * n, seed=seed, world=world, sheet_dir=out.parent)
    path = plot_condition_curves(curves, out)
    out.with_suffix(".json").write_text(json.dumps(
        {"n_per_condition": n, "seed": seed, "curves": curves, "background_false_positives": background}, indent=1))
    _print_false_positives(background, out.parent)
    Console().print(f"wrote {path} and {out.with_suffix('.json')}")


def _print_false_positives(background: dict, sheet_dir: Path, score: float = 0.5) -> None:
    for name, b in background.items():
        sheet = f" (views: {sheet_dir / f'{name}_false_positives.png'})" if b["hits"] else ""
        Console().print(f"{name}: a vehicle box of {score:g}+ in {b['with_vehicle_box']}/{b['views']} "
                        f"background-only views ({b['rate']:.1%}){sheet}")


@detectors_app.command("response")
def detectors_response(
    detector: str = typer.Option("yolov8n-onnx", help="registered detector to measure"),
    n: int = typer.Option(80, min=1, help="views per lighting x weather condition (15 conditions), on any road"),
    n_far: int = typer.Option(80, min=0, help="further views per condition on the far road, zoom 1-2 (12-40 px tall)"),
    zoom_max: float = typer.Option(3.0, min=1.0, help="the any-road views are zoomed log-uniformly from 1 to this"),
    n_cut: int = typer.Option(80, min=0, help="further views per condition at any zoom with the camera aimed off the target "
                              "(up to --aim-offset of the field of view): targets cut by the frame edge"),
    aim_offset: float = typer.Option(0.6, min=0.0, max=2.0, help="how far off the target the cut views aim (fraction of the field of view)"),
    seed: int = typer.Option(0, min=0),
    out: Optional[Path] = typer.Option(None, help="table to write (default detectors/weights/DETECTOR.response.json, "
                                       "which PTZSurrogate-v0 reads)"),
) -> None:
    """Measure a detector's score against box height per lighting x weather: the table PTZSurrogate-v0 draws from."""
    from detectors.registry import get_entry
    from detectors.response import measure_response, plot_response, response_table_path

    get_entry(detector)  # an unknown name fails here, with "did you mean", before anything renders
    table = measure_response(detector, n=n, n_far=n_far, zoom_max=zoom_max, n_cut=n_cut, aim_offset=aim_offset, seed=seed)
    table.command = " ".join(["harness detectors response", f"--detector {detector}", f"--n {n}", f"--n-far {n_far}",
                              f"--zoom-max {zoom_max:g}", f"--n-cut {n_cut}", f"--aim-offset {aim_offset:g}", f"--seed {seed}"])
    path = table.save(out or response_table_path(detector))
    figure = plot_response(table, path.with_suffix(".png"))
    Console().print(f"wrote {path} and {figure} ({detector} {table.detector_version})")


def _measured_names(names: Optional[list[str]], weights: Optional[Path]) -> list[str]:
    """The detectors a measuring command runs: the named ones (default: every shipped one), or one with candidate weights."""
    names = names or list(_SHIPPED_DETECTORS)
    if weights is not None:
        if len(names) != 1:
            raise UserError(f"--weights needs exactly one --detector (got {len(names)}: {', '.join(names)})")
        if not weights.is_file():
            raise UserError(f"--weights {weights}: no such file")
    return names


def _make_measured(names: list[str], weights: Optional[Path]) -> dict:
    """Build the detectors ``_measured_names`` checked (loading models: after every cheaper check)."""
    from detectors.registry import make_detector

    return {name: make_detector(name, **({"weights": str(weights)} if weights else {})) for name in names}  # DetectorError: exit 2


@detectors_app.command("false-positives")
def detectors_false_positives(
    detector: Optional[list[str]] = typer.Option(None, help="detectors to measure (default: every shipped one)"),
    weights: Optional[Path] = typer.Option(None, help="weights for the one --detector given (a candidate not yet shipped, "
                                           "e.g. --detector frcnn-onnx --weights runs/detectors/frcnn/frcnn.onnx)"),
    n: int = typer.Option(200, min=1, help="views to render (those with an object still in sight are dropped)"),
    seed: int = typer.Option(0, min=0),
    score: float = typer.Option(0.5, min=0.0, max=1.0, help="a vehicle box this sure or surer counts"),
    out: Path = typer.Option(Path("runs/false-positives"), help="folder for NAME_false_positives.png and results.json"),
) -> None:
    """Count vehicle boxes on background-only views (sky, buildings, trees, road), and show the views each detector fired on."""
    from detectors.curves import background_false_positives

    dets = _make_measured(_measured_names(detector, weights), weights)
    background = background_false_positives(dets, n=n, seed=seed, score=score, sheet_dir=out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps({"n": n, "seed": seed, "score": score, "weights": str(weights) if weights else None,
                                                  "background_false_positives": background}, indent=1))
    _print_false_positives(background, out, score)


@detectors_app.command("evaluate")
def detectors_evaluate(
    data: Path = typer.Option(..., help="a rendered data set (harness detectors dataset --out DIR)"),
    detector: Optional[list[str]] = typer.Option(None, help="detectors to measure (default: every shipped one)"),
    weights: Optional[Path] = typer.Option(None, help="weights for the one --detector given (a candidate not yet shipped)"),
    split: str = typer.Option("val", help="val or train"),
    out: Optional[Path] = typer.Option(None, help="write the figures here as JSON too"),
) -> None:
    """Compare detectors on a labelled split: mAP@0.5, decoys taken for vehicles, median confidence by size."""
    from detectors.evaluate import load_split, validation_summary

    names = _measured_names(detector, weights)
    if split not in ("val", "train"):
        raise UserError(f"--split must be val or train, not {split!r}")
    if not (data / "images" / split).is_dir():
        raise UserError(f"no {split} split at {data}: render one with `harness detectors dataset --out {data}`")
    dets = _make_measured(names, weights)
    samples = load_split(data, split)
    summary = {name: validation_summary(det, samples) for name, det in dets.items()}
    bins = list(next(iter(summary.values()))["median_confidence"])
    table = Table(title=f"{data} ({split}, {len(samples)} images)",
                  caption="mAP@0.5 by class; decoys and empty images with a vehicle box of 0.5+; median vehicle confidence by height")
    for col in ("detector", "mAP veh", "mAP decoy", "decoys as veh", "empty as veh", *bins):
        table.add_column(col, no_wrap=col == "detector")
    fmt = lambda v, pct=False: "-" if v is None else (f"{v:.1%}" if pct else f"{v:.3f}")  # noqa: E731
    for name, r in summary.items():
        table.add_row(name, fmt(r["map50_vehicle"]), fmt(r["map50_decoy"]), fmt(r["decoys_as_vehicle"], True),
                      fmt(r["background_images_with_vehicle"], True), *(fmt(r["median_confidence"][b]) for b in bins))
    Console().print(table)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"data": str(data), "split": split, "weights": str(weights) if weights else None,
                                   "summary": summary}, indent=1))


@detectors_app.command("list")
def detectors_list() -> None:
    """The registered detectors, whether their weights are shipped, and their version (what results record)."""
    from detectors.registry import WEIGHTS_DIR, detector_version, list_detectors

    table = Table(title="detectors")
    for col in ("name", "weights", "version", "description"):
        table.add_column(col, no_wrap=col == "version")
    for name, e in list_detectors().items():
        w = e.kwargs.get("weights")
        state = "-" if not w else (w if (WEIGHTS_DIR / w).is_file() else f"{w} (missing)")
        table.add_row(name, state, detector_version(name) or "-", e.description)
    Console().print(table)


@detectors_app.command("bench")
def detectors_bench(frames: int = typer.Option(30, min=1), threads: int = typer.Option(2, min=1)) -> None:
    """Print inference ms per frame at the env's resolution: PyTorch against ONNX Runtime."""
    from detectors.bench import benchmark

    _print_figures(f"detector inference, {threads} CPU threads", benchmark(frames, threads=threads))


@detectors_app.command("export")
def detectors_export(
    name: str = typer.Argument(..., help="yolov8n, ssdlite, frcnn or yolox-nano"),
    weights: Optional[Path] = typer.Option(None, help="checkpoint (default: the shipped one)"),
    out: Optional[Path] = typer.Option(None, help="ONNX file to write"),
) -> None:
    """Export a trained detector to ONNX (ONNX Runtime runs it through the `onnx` entry)."""
    from detectors.registry import WEIGHTS_DIR
    from detectors.yolo import check_weights

    if name == "yolov8n":
        from detectors.yolo_train import export_yolo_onnx

        src = check_weights(weights or WEIGHTS_DIR / "yolov8n.pt")
        path = export_yolo_onnx(src)
    elif name in ("ssdlite", "frcnn"):
        from detectors.torchvision_models import export_torchvision_onnx

        src = check_weights(weights or WEIGHTS_DIR / f"{name}.pt")
        path = export_torchvision_onnx(name, src, out or src.with_suffix(".onnx"))
    elif name == "yolox-nano":
        from detectors.yolox_train import export_yolox_onnx

        src = check_weights(weights or WEIGHTS_DIR / "yolox-nano.pt")
        path = export_yolox_onnx(src, out or src.with_suffix(".onnx"))
    else:
        raise UserError(f"cannot export {name!r}: choose yolov8n, ssdlite, frcnn or yolox-nano")
    if out and Path(path) != out:
        Path(path).replace(out)
        path = out
    Console().print(f"wrote {path}")


@detectors_app.command("train")
def detectors_train(
    name: str = typer.Argument(..., help="yolov8n, ssdlite, frcnn or yolox-nano"),
    data: Path = typer.Option(Path("runs/datasets/synth"), help="data set folder"),
    epochs: int = typer.Option(10, min=1),
    batch: int = typer.Option(16, min=1),
    imgsz: int = typer.Option(320, min=32),
    lr: float = typer.Option(0.0, min=0.0, help="0: the model's default"),
    seed: int = typer.Option(0, min=0),
    out: Path = typer.Option(Path("runs/detectors"), help="checkpoints and logs"),
    install: bool = typer.Option(True, help="copy the weights and card into detectors/weights/"),
    resume: bool = typer.Option(False, help="continue from the last checkpoint"),
    init: Optional[Path] = typer.Option(None, help="fine-tune from these weights instead of from scratch"),
    backbone_from: Optional[Path] = typer.Option(None, help="frcnn: start the backbone from these SSDlite weights"),
    score_target: str = typer.Option("iou", help="yolov8n: iou (ultralytics' targets), peak (best anchor towards 1) or binary (every assigned anchor towards 1); yolox-nano: iou (YOLOX's) or binary"),
    device: str = typer.Option("cpu", help="train on cpu, cuda or auto (CUDA where PyTorch sees a GPU)"),
    min_negatives: Optional[int] = typer.Option(None, help="ssdlite: hard negatives per image at least (default 32; 0: torchvision's 3 per matched anchor)"),
) -> None:
    """Train a detector with progress and checkpoints; validate (mAP@0.5), plot, export ONNX, ship."""
    from detectors.base import DetectorError
    from detectors.train import TrainConfig, train_detector

    if min_negatives is not None and name != "ssdlite":
        raise DetectorError(f"--min-negatives applies to ssdlite only (an SSD loss term), not {name}")
    extra = {} if min_negatives is None else {"min_negatives": min_negatives}

    cfg = TrainConfig(name=name, data=str(data), epochs=epochs, batch=batch, imgsz=imgsz, lr=lr, seed=seed,
                      out=str(out), install=install, resume=resume, init=str(init) if init else "",
                      backbone_from=str(backbone_from) if backbone_from else "", score_target=score_target, device=device,
                      **extra)
    card = train_detector(cfg, command="harness " + " ".join(sys.argv[1:]))
    Console().print(f"{name}: val mAP@0.5 vehicle {card['val_map50_vehicle']:.3f}, decoy {card['val_map50_decoy']:.3f}; "
                    f"trained in {card['train_seconds'] / 60:.1f} min")


@detectors_app.command("ship")
def detectors_ship(
    name: str = typer.Argument(..., help="yolov8n, ssdlite, frcnn or yolox-nano"),
    run_dir: Path = typer.Option(..., "--run", help="the training run to ship: OUT/NAME of `harness detectors train NAME --out OUT --no-install`"),
    evaluate: Optional[list[Path]] = typer.Option(None, help="JSON of `harness detectors evaluate --weights W --out PATH` on this run's weights"),
    false_positives: Optional[list[Path]] = typer.Option(None, help="folder of `harness detectors false-positives --weights W --out DIR` on this run's weights"),
    first_frames: Optional[list[Path]] = typer.Option(None, help="JSON of `harness first-frames SUITE --detectors D --weights W --out PATH` on this run's weights"),
    premise: Optional[list[Path]] = typer.Option(None, help="a premise run folder: its episodes of this run's weights (ship first, then `harness run premise --resume`)"),
) -> None:
    """Ship a training run's weights and card into detectors/weights/, with the figures measured on them.

    Ship again once more is measured (the premise suite runs on shipped weights only): the figures a card of
    the same version holds are kept, those given again replaced."""
    from detectors.registry import WEIGHTS_DIR
    from detectors.ship import evaluation_figures, false_positive_figures, first_frame_figures, install, run_files

    run = run_files(name, run_dir)
    measured = {"evaluate": {str(p): evaluation_figures(p, run) for p in evaluate or []},
                "false_positives": {str(p): false_positive_figures(p, run) for p in false_positives or []},
                "first_frames": {str(p): first_frame_figures(p, run) for p in first_frames or []},
                "premise": {str(p): _premise_figures(p, run.version) for p in premise or []}}
    shipped_path = WEIGHTS_DIR / f"{name}.json"
    shipped = json.loads(shipped_path.read_text()) if shipped_path.is_file() else {}
    if shipped.get("version") == run.version:  # a second ship of the same weights adds to what was measured
        measured = {kind: shipped.get("measured", {}).get(kind, {}) | figures for kind, figures in measured.items()}
    command = " ".join([f"harness detectors ship {name} --run {run_dir}", *(f"--evaluate {p}" for p in evaluate or []),
                        *(f"--false-positives {p}" for p in false_positives or []),
                        *(f"--first-frames {p}" for p in first_frames or []), *(f"--premise {p}" for p in premise or [])])
    card = run.card | {"version": run.version, "installed": f"by {command}", "measured": measured}
    path = install(name, run, card, WEIGHTS_DIR)
    Console().print(f"shipped {name} {run.version} from {run_dir} ({path})")
    for source, f in measured["false_positives"].items():
        Console().print(f"  background views with a vehicle box of {f['score']:g}+: {f['with_vehicle_box']}/{f['views']} ({source})")
    for source, f in measured["evaluate"].items():
        Console().print(f"  {f['data']} ({f['split']}): mAP@0.5 vehicle {f['figures']['map50_vehicle']:.3f}, "
                        f"decoy {f['figures']['map50_decoy']:.3f} ({source})")
    for source, f in measured["first_frames"].items():
        for cell in f["cells"]:
            conf = next((v for k, v in cell.items() if k.startswith("conf ")), None)
            taken = next((v for k, v in cell.items() if k.startswith("vehicle 0.5+ ")), None)
            Console().print(f"  first frames, {cell['suite']} / {cell['cell']} ({cell['subject']}): mean confidence {conf:.2f}, "
                            f"a vehicle box of 0.5+ in {taken:.0%}")
    for source, by_detector in measured["premise"].items():
        for entry, groups in by_detector.items():
            daylight = "; ".join(f"{key.split(', ')[-1]} {g['successes']}/{g['episodes']}"
                                 for key, g in groups.items() if key.startswith("daylight"))
            Console().print(f"  premise, {entry} oracle in daylight: {daylight} ({source})")
    if name == "yolov8n":
        Console().print("  new in-loop weights make the learned policies stale: `bash scripts/train_policies.sh` retrains them")


def _premise_figures(run_dir: Path, version: str) -> dict:
    """The oracle's premise figures, per detector entry, over a premise run's episodes of weights ``version``."""
    from eval.runner import read_results
    from eval.tables import premise_summary

    if not (run_dir / "results.jsonl").is_file():
        raise UserError(f"no premise run at {run_dir} (no results.jsonl)")
    episodes = [r for r in read_results(run_dir) if r.get("suite") == "premise" and r.get("detector_version") == version]
    if not episodes:
        raise UserError(f"{run_dir} has no premise episodes of version {version}: ship the weights, run "
                        f"`harness run premise --scale paper --out {run_dir} --resume`, then ship again with --premise {run_dir}")
    return premise_summary(episodes)


# --- training ------------------------------------------------------------------------
@app.command()
def train(
    config: Optional[Path] = typer.Option(None, "--config", "-c", help="YAML config (keys of harness.train.DQNConfig)"),
    overrides: Optional[List[str]] = typer.Argument(None, help="key=value overrides, e.g. total_timesteps=20000 reward.use_pos=false"),
    resume: bool = typer.Option(False, help="continue the run in `out` from its last checkpoint"),
    ship: Optional[str] = typer.Option(None, help="also copy the policy into harness/shipped_policies/NAME/ with its card"),
) -> None:
    """Train a DQN policy (paper hyperparameters by default) with SB3."""
    from harness.train import load_config, train as run_training

    cfg = load_config(config, overrides or [])
    from detectors.registry import get_entry

    get_entry(cfg.detector)  # unknown detector: fail before starting workers
    if ship:
        # load what shipping needs now: a training takes hours, and code edited meanwhile must not break its end
        import harness.inspect_policy  # noqa: F401
        import harness.policies  # noqa: F401
    path = run_training(cfg, resume=resume)
    Console().print(f"policy saved to {path}")
    if ship:
        from harness.train import ship_policy

        dest = ship_policy(path.parent, ship, command="harness " + " ".join(sys.argv[1:]))
        Console().print(f"shipped to {dest}")


@app.command("learning-curve")
def learning_curve_cmd(
    run_dirs: list[Path] = typer.Argument(..., help="training run folders (runs/train/NAME) or shipped policies' folders; "
                                          "several are drawn on one plot"),
    out: Optional[Path] = typer.Option(None, help="PNG to write (default RUN_DIR/learning_curve.png; "
                                       "runs/learning-curves.png for several runs)"),
    window: int = typer.Option(50, min=1, help="episodes in the rolling mean"),
) -> None:
    """Plot episode return and success rate against training steps, also while a training runs."""
    from harness.train import learning_curve, plot_learning_curve

    curves = {}
    for run_dir in run_dirs:
        try:
            curves[run_dir] = learning_curve(run_dir, window)
        except ValueError as e:
            raise UserError(str(e)) from None
    if out is None and len(run_dirs) > 1:
        out = Path("runs/learning-curves.png")
    path = plot_learning_curve(run_dirs if len(run_dirs) > 1 else run_dirs[0], out, window)
    for run_dir, curve in curves.items():
        Console().print(f"{run_dir}: {len(curve['r'])} episodes, {int(curve['steps'][-1]):,} steps; success rate over the "
                        f"last {window}: {curve['success_rate'][-1]:.0%}, mean return {curve['r_mean'][-1]:.1f}")
    Console().print(f"wrote {path}")


@app.command("training-scenes")
def training_scenes_cmd(
    run_dir: Path = typer.Argument(..., help="a training run folder (runs/train/NAME), a shipped policy's folder or a stash"),
    config: Optional[Path] = typer.Option(None, help="its training config (default RUN_DIR/config.yaml)"),
    by: str = typer.Option("weather,lighting,route,speed,decoy",
                           help="comma-separated groupings; join two with + to cross them (route+lighting)"),
    from_step: int = typer.Option(0, min=0, help="only episodes that ended after this training step "
                                  "(e.g. the last 20,000 steps: what the replay buffer holds at the end)"),
    out: Optional[Path] = typer.Option(None, help="also write the table to this Markdown file"),
) -> None:
    """Where a training's steps went: episodes, share of the steps and success per scene group."""
    from harness.training_scenes import GROUPINGS, scenes_table, training_episodes

    groupings = [g.strip() for g in by.split(",") if g.strip()]
    unknown = [n for g in groupings for n in g.split("+") if n not in GROUPINGS]
    if unknown:
        raise UserError(f"--by: unknown grouping {', '.join(unknown)}; choose from {', '.join(GROUPINGS)}")
    try:
        episodes = training_episodes(run_dir, config)
    except (OSError, ValueError, KeyError) as e:
        raise UserError(f"{run_dir}: {e}") from None
    episodes = [e for e in episodes if e.step > from_step]
    if not episodes:
        raise UserError(f"{run_dir}: no episode ended after step {from_step:,}")
    table = scenes_table(episodes, groupings)
    head = (f"{len(episodes)} episodes, {sum(e.length for e in episodes):,} steps, "
            f"ending after step {from_step:,} ({run_dir})")
    print(head + "\n\n" + table)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(head + "\n\n" + table + "\n")
        console.print(f"wrote {out}")


@app.command("surrogate-eval")
def surrogate_eval_cmd(
    policies: list[str] = typer.Argument(..., help="policies as the suites name them (dqn, servo, oracle, dqn:PATH, ...)"),
    suite: Optional[str] = typer.Option(None, help="draw the scenes as this suite's first cell draws them (e.g. confidence)"),
    cell: Optional[str] = typer.Option(None, help="with --suite: draw them as this cell does instead (e.g. 'target lost')"),
    config: Optional[Path] = typer.Option(None, help="draw the scenes as this training config does (default: harness/configs/dqn.yaml)"),
    episodes: int = typer.Option(50, min=1),
    seed: int = typer.Option(0, min=0),
    detector: str = typer.Option("yolov8n-onnx", help="whose measured response stands in for the detector"),
    draws: str = typer.Option("persistent", help="how the stand-in draws a frame's score: persistent (a quantile kept "
                              "for the episode, as the rendered world behaves) or independent (a fresh draw each frame)"),
) -> None:
    """Play policies on PTZSurrogate-v0 (the world's geometry, a detector's measured response): a check in seconds, not a result."""
    from harness.surrogate import evaluate_on_surrogate
    from harness.train import load_config

    if suite is not None and config is not None:
        raise UserError("give --suite or --config, not both")
    if cell is not None and suite is None:
        raise UserError("--cell names a cell of the suite given with --suite")
    if suite is not None:
        from eval.suite import load_suite

        cells = {c.name: c for c in load_suite(suite).cells}
        if cell is not None and cell not in cells:
            import difflib

            close = difflib.get_close_matches(cell, list(cells), n=1)
            raise UserError(f"--cell {cell!r}: suite {suite} has no such cell"
                            + (f" (did you mean {close[0]!r}?)" if close else f"; its cells: {', '.join(cells)}"))
        chosen = cells[cell] if cell is not None else next(iter(cells.values()))
        if chosen.aim == "decoy":
            raise UserError(f"--suite {suite}: cell {chosen.name!r} starts on a decoy, and the surrogate has no decoys")
        if chosen.scenario or chosen.cycle:
            raise UserError(f"--suite {suite}: cell {chosen.name!r} fixes or cycles scenario fields; "
                            "only a cell drawn from a distribution alone can be replayed here")
        scenarios, where = dict(chosen.distribution), f"suite {suite}, cell {chosen.name}"
        if chosen.aim == "away":  # the camera starts aimed just past the target, as the suite's cell does
            scenarios["away_prob"] = 1.0
    else:
        config = config or Path("harness/configs/dqn.yaml")
        try:
            scenarios, where = load_config(config).scenarios, f"training scenes of {config}"
        except (OSError, ValueError) as e:
            raise UserError(f"--config {config}: {e}") from None
    table = Table(title=f"PTZSurrogate-v0 ({detector}'s measured response, {draws} draws), {episodes} episodes: {where}")
    away = float(scenarios.get("away_prob", 0.0)) > 0  # scenes aimed past the target: count the sides
    columns = ("policy", "success", "R_total", "actions (median)", "zoom_in share", "final zoom (median)")
    for col in columns + (("aimed away: target right / left",) if away else ()):
        table.add_column(col, justify="left" if col == "policy" else "right", no_wrap=col == "policy")
    for name in policies:
        r = evaluate_on_surrogate(name, scenarios, episodes, seed, detector, draws=draws)
        # dqn:runs/surrogate/NAME/policy.zip is shown as dqn:surrogate/NAME
        label = "dqn:" + "/".join(Path(name[4:]).parts[-3:-1]) if name.startswith("dqn:") and name.endswith("policy.zip") else name
        sides = (f"{r['right_successes']}/{r['right_episodes']} / {r['left_successes']}/{r['left_episodes']}",) if away else ()
        table.add_row(label, f"{r['success']:.0%}", f"{r['R_total']:.1f}", f"{r['steps_median']:.0f}",
                      f"{r['zoom_in_share']:.1%}", f"{r['final_zoom_median']:.2f}", *sides)
    Console().print(table)


@app.command("select-checkpoint")
def select_checkpoint_cmd(
    run_dir: Path = typer.Argument(..., help="a training run folder (runs/train/NAME)"),
    episodes: int = typer.Option(30, min=2, help="greedy episodes per checkpoint, the same scenes for each"),
    last: Optional[int] = typer.Option(None, min=1, help="only the last N checkpoints (the final policy counts as one)"),
    workers: int = typer.Option(1, min=1, help="worker processes"),
    out: Optional[Path] = typer.Option(None, help="evaluation folder (default RUN_DIR/selection)"),
    max_steps: int = typer.Option(256, min=1, help="steps per episode (the suites' 256)"),
    resume: bool = typer.Option(False, help="continue an interrupted evaluation"),
    ship: Optional[str] = typer.Option(None, help="ship the best checkpoint as harness/shipped_policies/NAME/"),
) -> None:
    """Evaluate a run's checkpoints greedily on scenes drawn as its training drew them, and name the best."""
    from eval.checkpoints import best_of, select_checkpoint, write_selection

    try:
        scores = select_checkpoint(run_dir, out, episodes=episodes, last=last, workers=workers, max_steps=max_steps,
                                   resume=resume)
    except FileNotFoundError as e:
        raise UserError(str(e)) from None
    out = out or run_dir / "selection"
    table = write_selection(scores, out)
    print(table.read_text())
    best = best_of(scores)
    print(f"table:  {table}\nfigure: {out / 'selection.png'}")
    if ship:
        from harness.train import ship_policy

        # the card's config.yaml is the training's; the command is this one, which chose the checkpoint
        selection = {"steps": best.steps, "episodes": best.success.n, "success": round(best.success.mean, 3),
                     "R_total": round(best.r_total.mean, 1)}
        dest = ship_policy(run_dir, ship, command="harness " + " ".join(sys.argv[1:]), checkpoint=best.path,
                           selection=selection)
        Console().print(f"shipped {best.path.name} to {dest}")


@app.command("policy-map")
def policy_map_cmd(
    policy: str = typer.Argument("dqn", help="a shipped learned policy (dqn, dqn-no-rpos, ...) or dqn:PATH"),
    out: Optional[Path] = typer.Option(None, help="PNG to write (default runs/policy-maps/POLICY.png)"),
) -> None:
    """Draw a learned policy's greedy action over the state [s_x, s_y, s_a]: where it centres, zooms and stays."""
    from harness.inspect_policy import plot_action_map
    from harness.policies import DQNPolicy, make_policy

    pol = make_policy(policy)
    if not isinstance(pol, DQNPolicy):
        raise UserError(f"{policy!r} is a baseline: a policy map needs a learned policy (dqn, dqn-no-rpos, ... or dqn:PATH)")
    out = out or Path("runs/policy-maps") / f"{policy.replace(':', '_').replace('/', '_')}.png"
    info = plot_action_map(pol.model, out, title=policy)
    for k, v in info.items():
        Console().print(f"{k}: {v}")


@app.command()
def bench(
    what: str = typer.Argument("env", help="env, train or all"),
    detector: str = typer.Option("yolov8n-onnx"),
    workers: int = typer.Option(2, min=1, help="N for the vectorised-env figure"),
    steps: int = typer.Option(200, min=10),
    profile: bool = typer.Option(False, "--profile", help="env: where a step's time goes, against the floors measured in the same run"),
) -> None:
    """Print env steps/s (one process and N workers) and DQN training steps/s."""
    from harness import bench as b

    if what not in ("env", "train", "all"):
        raise UserError(f"unknown benchmark {what!r}: choose env, train or all")
    if profile and what in ("env", "all"):
        _print_profile(b.profile_env_step(detector, steps=max(steps, 100)))
    rows = []
    if what in ("env", "all"):
        rows.append(("env steps/s, 1 process", b.env_steps_per_second(detector, steps)))
        rows.append((f"env steps/s, {workers} worker processes", b.vec_env_steps_per_second(workers, detector, steps)))
    if what in ("train", "all"):
        rows.append(("DQN training steps/s (1 env)", b.train_steps_per_second(max(steps * 5, 1000), detector)))
    _print_figures("env and training throughput", rows, unit="steps/s")


def _print_profile(prof) -> None:
    out = Console()
    table = Table(title=f"one env step, by stage ({prof.steps} random-action steps)")
    table.add_column("stage")
    table.add_column("ms/step", justify="right")
    table.add_column("share", justify="right")
    for name, ms in prof.stages_ms.items():
        table.add_row(name, f"{ms:.2f}", f"{ms / prof.step_ms:.0%}")
    table.add_row("[bold]env step[/]", f"[bold]{prof.step_ms:.2f}[/]", "100%")
    out.print(table)
    floors = Table(title="floors and frames, measured in this run")
    floors.add_column("case")
    floors.add_column("ms", justify="right")
    for shader, ms in prof.plain_frame_ms.items():
        floors.add_row(f"plain SAPIEN scene frame, {shader} shader (40 boxes, 320x240)", f"{ms:.2f}")
    floors.add_row("detector alone on one env frame", f"{prof.detector_alone_ms:.2f}")
    for name, ms in prof.frame_ms.items():
        floors.add_row(f"world frame (World.render), {name}", f"{ms:.2f}")
    out.print(floors)
    for shader in prof.plain_frame_ms:
        r = prof.ratio(shader)
        verdict = "[green]meets[/]" if r <= 1.3 else "[red]misses[/]"
        out.print(
            f"env step / (plain {shader}-shader frame + detector) = {prof.step_ms:.1f} / {prof.floor_ms(shader):.1f} = "
            f"[bold]{r:.2f}[/] ({verdict} the 1.3 target)"
        )


@app.command("first-frames")
def first_frames_cmd(
    suite: str = typer.Argument("confidence", help="suite whose scenarios to look at (a group suite: all its parts)"),
    detectors: Optional[str] = typer.Option(None, help="comma-separated detectors (default: the suite's)"),
    episodes: int = typer.Option(8, min=1, help="scenarios per cell"),
    weights: Optional[Path] = typer.Option(None, help="weights for the one detector named (a candidate not yet shipped)"),
    out: Optional[Path] = typer.Option(None, help="write each cell's figures here as JSON too"),
) -> None:
    """Each suite cell's first frames: target size in pixels and each detector's confidence, camera as placed
    (in the false-target suite: the decoy's, and how often it is taken for a vehicle)."""
    from eval.first_frames import first_frames, summary
    from eval.suite import load_suite

    dets = [d.strip() for d in detectors.split(",") if d.strip()] if detectors else None
    if weights is not None and len(dets or []) != 1:
        raise UserError(f"--weights needs exactly one detector in --detectors (got {', '.join(dets) if dets else 'the suite default'})")
    if weights is not None and not weights.is_file():
        raise UserError(f"--weights {weights}: no such file")
    load_suite(suite)  # an unknown suite fails here, with "did you mean", before the world is built
    rows = first_frames(suite, dets, episodes, weights=str(weights) if weights else None)
    table = Table(title=f"first frames, {episodes} scenarios a cell (Table 1's 'detector alone': paper 0.65-0.83)")
    summaries = [summary(r) for r in rows]
    keys = list(summaries[0])
    table.add_column("suite / cell (subject)")
    for k in keys:
        table.add_column(k.replace("_", " "), justify="right")
    for r, s in zip(rows, summaries):
        table.add_row(f"{r.suite} / {r.cell} ({r.subject})", *(f"{s[k]:.3f}" if "area" in k else f"{s[k]:.2f}" for k in keys))
    Console().print(table)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        cells = [{"suite": r.suite, "cell": r.cell, "subject": r.subject, **s} for r, s in zip(rows, summaries)]
        out.write_text(json.dumps({"suite": suite, "episodes": episodes, "weights": str(weights) if weights else None,
                                   "cells": cells}, indent=1))


# --- experiment suites ------------------------------------------------------------------
@app.command()
def run(
    suite: str = typer.Argument(..., help="suite name (eval/suites/*.yaml) or a YAML path"),
    scale: str = typer.Option("quick", help="quick or paper (episodes per cell)"),
    detectors: Optional[str] = typer.Option(None, help="comma-separated detectors replacing the suite's"),
    policy: Optional[str] = typer.Option(None, help="learned policy replacing the suite's (baselines stay): dqn, dqn:PATH, dqn@eps=0.05"),
    workers: int = typer.Option(1, min=1, help="worker processes (each keeps its SAPIEN scene)"),
    executor: str = typer.Option("local", help="local or ray"),
    out: Optional[Path] = typer.Option(None, help="run folder (default runs/SUITE-SCALE)"),
    resume: bool = typer.Option(False, help="continue an interrupted run, skipping finished episodes"),
    logs: bool = typer.Option(True, help="write an MCAP and a Rerun file per episode"),
    log_sample: Optional[int] = typer.Option(None, min=0, help="log only the first N episodes of each cell, policy and "
                                             "detector (default: all; the results file always holds every episode)"),
    skip_stale: bool = typer.Option(False, help="leave out the episodes of stale policies (trained against other "
                                    "detector weights) for a --resume once they are retrained"),
    tables_out: Optional[Path] = typer.Option(None, "--tables", help="folder for the tables and figures (default "
                                              "OUT/tables; OUT itself refreshes a committed results folder in place)"),
    dry_run: bool = typer.Option(False, help="print what is left to run (by suite, policy and detector, and what runs "
                                 "again for retrained weights) and a time estimate; run and write nothing"),
) -> None:
    """Run a named experiment suite, then write its tables and figures."""
    from eval.report import write_report
    from eval.runner import run_suite

    out = out or Path("runs") / f"{suite}-{scale}"
    dets = [d.strip() for d in detectors.split(",") if d.strip()] if detectors else None
    if dry_run:
        _print_remaining(suite, scale, out, dets, policy, workers, executor, resume, logs, log_sample, skip_stale)
        return
    run_dir = run_suite(suite, scale=scale, out=out, detectors=dets, policy=policy, workers=workers, executor=executor,
                        resume=resume, log_episodes=logs, log_sample=log_sample, skip_stale=skip_stale)
    tables_dir = write_report(run_dir, tables_out or run_dir / "tables")
    # plain print: rich would wrap long table rows at 80 columns when not on a terminal
    print((tables_dir / "tables.md").read_text())
    print(f"results:  {run_dir / 'results.jsonl'}")
    print(f"tables:   {tables_dir / 'tables.md'} (and .csv, .tex, figures)")
    if logs:
        print(f"episodes: {run_dir / 'episodes'} (open with `harness view {run_dir / 'episodes'}`)")


def _print_remaining(suite, scale, out, dets, policy, workers, executor, resume, logs, log_sample, skip_stale) -> None:
    """``harness run --dry-run``: the plan's remaining episodes as a table, and the time they would take."""
    from eval.runner import plan_run, remaining

    plan = plan_run(suite, scale, out, dets, policy, executor, resume, logs, log_sample, skip_stale)
    rows, seconds = remaining(plan, workers)
    table = Table()
    for col in ("suite", "policy", "detector", "to run", "of them again", "planned"):
        table.add_column(col, justify="right" if col in ("to run", "of them again", "planned") else "left")
    for r in rows:
        table.add_row(r["suite"], r["policy"], r["detector"], str(r["to_run"]), str(r["again"]), str(r["planned"]))
    console = Console(width=max(100, Console().width))
    console.print(f"{plan.suite.name} ({scale}) in {out}: {len(plan.todo)} of {len(plan.jobs)} episodes to run", soft_wrap=True)
    console.print(table)
    if plan.skipped:
        console.print(f"left out (--skip-stale): {len(plan.skipped)} episodes of stale policies")
    if seconds is None:
        console.print("time: no episodes recorded in this run yet to estimate from")
    else:
        took = f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.0f} min"
        console.print(f"time: about {took} with {workers} worker(s), from this run's recorded episode times")


@app.command()
def tables(
    run_dir: Path = typer.Argument(..., help="a run folder written by `harness run`"),
    out: Path = typer.Option(Path("results"), help="folder for the tables and figures"),
) -> None:
    """Write Tables 1-4 (Markdown, CSV, LaTeX) and the figures for a run."""
    from eval.report import write_report

    path = write_report(run_dir, out)
    Console().print(f"wrote tables and figures to {path}")


#: Modules that add their own commands: each defines ``register(app: typer.Typer)``.
_COMMAND_MODULES: tuple[str, ...] = ("harness.logging.commands", "harness.remote.commands")


def _register_command_modules() -> None:
    import importlib

    for name in _COMMAND_MODULES:
        importlib.import_module(name).register(app)


_register_command_modules()


def main(argv: Optional[List[str]] = None) -> None:
    """Entry point of the ``harness`` console command."""
    from pydantic import ValidationError

    try:
        app(args=argv, standalone_mode=False)
    except UserError as e:
        console.print(f"[bold red]error:[/] {e}")
        sys.exit(2)
    except ValidationError as e:
        console.print(f"[bold red]invalid configuration:[/] {_validation_message(e)}")
        sys.exit(2)
    except (FileNotFoundError, ValueError, KeyError) as e:
        console.print(f"[bold red]error:[/] {e}")
        sys.exit(2)
    except typer.Exit as e:
        sys.exit(e.exit_code)
    except typer.Abort:
        sys.exit(1)
    except Exception as e:
        # usage errors (an unknown command or option) carry their own message and exit code; typer 0.29
        # raises those of the click it vendors (typer._click), not click's, so they are told by their shape
        if callable(getattr(e, "show", None)) and isinstance(getattr(e, "exit_code", None), int):
            e.show()
            sys.exit(e.exit_code)
        raise


def _validation_message(e) -> str:
    parts = []
    for err in e.errors():
        loc = ".".join(str(p) for p in err["loc"]) or "(root)"
        parts.append(f"{loc}: {err['msg']}")
    return "; ".join(parts)


if __name__ == "__main__":
    main()
