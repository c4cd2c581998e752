"""Video files: each format decoded back, its frame count and the drawing's colours checked."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sandbox.cli.main import main
from sandbox.outputs.encode import GifEncoder, open_video

BLUE = (40, 110, 200)
RED = (205, 45, 35)
FLOOR = (236, 233, 224)


def scene(i: int) -> np.ndarray:
    """A floor with a blue band and a red square that moves 4 px per frame."""
    image = np.zeros((120, 160, 3), np.uint8)
    image[:] = FLOOR
    image[20:30, :] = BLUE
    image[60:80, 10 + 4 * i : 30 + 4 * i] = RED
    return image


def decode(path: Path) -> list[np.ndarray]:
    if path.suffix == ".gif":
        from PIL import Image, ImageSequence

        with Image.open(path) as gif:
            return [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(gif)]
    import av

    with av.open(str(path)) as container:
        return [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_each_format_decodes_with_its_colours_and_frames(suffix: str, tmp_path: Path) -> None:
    path = tmp_path / f"v{suffix}"
    encoder = open_video(path, 10.0, [BLUE, RED])
    for i in range(12):
        encoder.write(scene(i))
    encoder.close()
    assert encoder.codec == ("gif" if suffix == ".gif" else "h264")
    frames = decode(path)
    assert len(frames) == 12
    tolerance = 0 if suffix == ".gif" else 12  # the palette keeps them exactly; yuv420p
    for i, frame in enumerate(frames):
        assert np.abs(frame[25, 80].astype(int) - BLUE).max() <= tolerance
        assert np.abs(frame[70, 20 + 4 * i].astype(int) - RED).max() <= tolerance
        assert np.abs(frame[100, 80].astype(int) - FLOOR).max() <= tolerance


def test_the_mp4_is_h264_at_its_frame_rate(tmp_path: Path) -> None:
    import av

    path = tmp_path / "v.mp4"
    encoder = open_video(path, 10.0)
    for i in range(5):
        encoder.write(scene(i))
    encoder.close()
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        assert stream.codec_context.name == "h264"
        assert stream.average_rate == 10


def test_a_gif_is_held_under_its_size_bound(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    path = tmp_path / "noise.gif"
    encoder = GifEncoder(path, 10.0, [BLUE], max_bytes=200_000)
    for _ in range(20):  # noise does not compress: 20 x 300 x 400 px is about 2.4 MB
        encoder.write(rng.integers(0, 256, (300, 400, 3), dtype=np.uint8))
    encoder.close()
    assert path.stat().st_size <= 200_000
    assert len(decode(path)) == 20


def test_a_run_video_gif_keeps_the_overlay_colours(tmp_path: Path) -> None:
    video = tmp_path / "run.gif"
    assert main(
        [
            "run",
            "paper-circle",
            "--duration",
            "3",
            "-q",
            "--no-plots",
            "--out",
            str(tmp_path / "o"),
            "--video",
            str(video),
        ]
    ) in (0, 1)
    frames = decode(video)
    assert len(frames) == 31  # 10 frames/s over 3 s, and the one at t = 0
    last = frames[-1].reshape(-1, 3).astype(int)
    chroma = last.max(axis=1) - last.min(axis=1)
    assert chroma.max() >= 150  # the coloured lines are there, not grey
    for bgr in ((200, 120, 40), (40, 40, 220)):  # the reference and the path, drawn in BGR
        rgb = np.array(bgr[::-1])
        assert (np.abs(last - rgb).max(axis=1) == 0).sum() >= 20  # drawn after the scaling


@pytest.mark.parametrize("fmt", ["jpg", "png"])
def test_frames_are_written_as_asked_and_their_size_printed(
    fmt: str, tmp_path: Path, capsys: Any
) -> None:
    import cv2

    assert (
        main(
            [
                "frames",
                "paper-circle",
                "--out",
                str(tmp_path),
                "--duration",
                "0.5",
                "-q",
                "--format",
                fmt,
                "--png-level",
                "9",
                "--jpeg-quality",
                "80",
            ]
        )
        == 0
    )
    files = sorted(tmp_path.glob(f"frame_*.{fmt}"))
    assert len(files) == 8  # 15 frames/s over 0.5 s, and the one at t = 0
    assert cv2.imread(str(files[0])).shape == (480, 640, 3)
    size_mb = sum(f.stat().st_size for f in files) / 1e6
    out = capsys.readouterr().out
    assert f"8 {fmt.upper()} frames" in out and f"{size_mb:.1f} MB" in out


def test_bad_png_level_is_one_clear_error(tmp_path: Path, capsys: Any) -> None:
    assert main(["frames", "paper-circle", "--out", str(tmp_path), "--png-level", "12"]) == 2
    assert "--png-level must be 0 to 9" in capsys.readouterr().err


def test_without_h264_the_mp4_falls_back_to_mp4v(tmp_path: Path, monkeypatch: Any) -> None:
    import cv2

    from sandbox.outputs import encode

    def unavailable(*args: Any) -> None:
        raise ImportError("no PyAV")

    monkeypatch.setattr(encode, "H264Encoder", unavailable)
    path = tmp_path / "v.mp4"
    encoder = open_video(path, 10.0)
    for i in range(6):
        encoder.write(scene(i))
    encoder.close()
    assert encoder.codec == "mp4v"
    capture = cv2.VideoCapture(str(path))
    ok, frame = capture.read()
    assert ok and capture.get(cv2.CAP_PROP_FRAME_COUNT) == 6
    assert np.abs(frame[25, 80, ::-1].astype(int) - BLUE).max() <= 24  # BGR back to RGB
