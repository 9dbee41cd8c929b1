"""``victimfusion detect``: run the configured detectors on image files (thesis 4.2, 5.3, 5.4)."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from .common import check_writable_file, fail, load_config_or_exit, say


def detect(
    config: Path | None = typer.Option(None, "--config", "-c", help="YAML config file."),
    detector: list[str] = typer.Option(
        [], "--detector", "-d", help="Run only this detector instance (repeatable)."
    ),
    color: Path | None = typer.Option(None, "--color", help="Colour image (BGR 8-bit)."),
    depth: Path | None = typer.Option(
        None, "--depth", help="Depth image: 16-bit millimetres (16UC1) or 32-bit metres."
    ),
    thermal: Path | None = typer.Option(
        None, "--thermal", help="Thermal image, 16-bit, value = degrees C * 10 + 1000."
    ),
    camera: Path | None = typer.Option(
        None, "--camera", help="ROS camera-calibration YAML of the RGB-D camera."
    ),
    thermal_camera: Path | None = typer.Option(
        None, "--thermal-camera", help="ROS camera-calibration YAML of the thermal camera."
    ),
    map_file: Path | None = typer.Option(
        None,
        "--map",
        help="map_server YAML the heat detector casts its rays through (default: the "
        "config's map.file).",
    ),
    pose: str | None = typer.Option(
        None,
        "--pose",
        help="The camera's body frame in map as x,y,z,qx,qy,qz,qw (default: the "
        "origin, looking along +x).",
    ),
    stamp: float = typer.Option(0.0, "--stamp", help="Stamp of the batches, in seconds."),
    annotate: Path | None = typer.Option(
        None, "--annotate", help="Write a PNG with the features drawn as ellipses."
    ),
) -> None:
    """Run the configured detectors on images; print one FeatureBatch JSON line per detector.

    Only the detectors that the given images allow run. Without --camera the
    camera's intrinsics follow from the image size and a 58 degree horizontal
    field of view; without --map (and no map.file in the config) heat features
    are placed at the detector's default_distance_m along their rays.
    """
    import cv2

    from ..errors import VictimFusionError
    from ..runtime.detect_stage import detect_files
    from ..runtime.jsonl import jsonl_line
    from ..runtime.maps import caster_for

    cfg = load_config_or_exit(config)
    if annotate is not None:  # before any output
        if annotate.suffix.lower() not in (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"):
            raise fail(f"{annotate}: --annotate needs an image file name (.png, .jpg, ...)")
        check_writable_file(annotate, "--annotate")
    try:
        # --map, else the config's map (with its floor and ceiling), else none
        if map_file is not None:
            from ..geometry.visibility import load_map

            caster = load_map(map_file, floor=cfg.map.floor, ceiling=cfg.map.ceiling)
        else:
            caster = caster_for(cfg, None)
        batches, image = detect_files(
            cfg, detector, caster, annotate is not None, say, color=color, depth=depth,
            thermal=thermal, camera=camera, thermal_camera=thermal_camera, pose=pose,
            stamp=stamp,
        )
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    for batch in batches:
        sys.stdout.write(jsonl_line(batch))
    if annotate is not None and image is not None:
        if not cv2.imwrite(str(annotate), image):
            raise fail(f"{annotate}: cannot write the annotated image")
        say(f"annotated image -> {annotate}")
