"""`kansei serve --preview` end to end: ffmpeg reads the face the engine is animating."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys

import cv2
import numpy as np
from conftest import ROOT

PREVIEW = re.compile(r"preview: (http://127\.0\.0\.1:\d+/preview\.mjpg)")


def test_serve_preview_streams_mjpeg() -> None:
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "streamer",
            "serve",
            "--ws",
            "127.0.0.1:0",
            "--preview",
            "127.0.0.1:0",
            "--fps",
            "30",
        ],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stderr is not None
        url = None
        for line in proc.stderr:
            m = PREVIEW.search(line)
            if m:
                url = m.group(1)
                break
        assert url is not None, "no preview line logged"
        probe = subprocess.run(
            [
                "/usr/bin/ffprobe",
                "-v",
                "error",
                "-f",
                "mpjpeg",
                "-show_entries",
                "stream=codec_name,width,height",
                "-of",
                "json",
                url,
            ],
            capture_output=True,
            text=True,
            timeout=60,
            check=True,
        )
        stream = json.loads(probe.stdout)["streams"][0]
        assert stream["codec_name"] == "mjpeg" and stream["width"] > 0
        grab = subprocess.run(
            [
                "/usr/bin/ffmpeg",
                "-v",
                "error",
                "-f",
                "mpjpeg",
                "-i",
                url,
                "-frames:v",
                "1",
                "-f",
                "image2pipe",
                "-c:v",
                "png",
                "-",
            ],
            capture_output=True,
            timeout=60,
            check=True,
        )
        frame = cv2.imdecode(np.frombuffer(grab.stdout, np.uint8), cv2.IMREAD_COLOR)
        h, w = frame.shape[:2]
        skin = np.array([160, 198, 242], np.int16)  # BGR of the face's skin
        centre = frame[h // 3 : 2 * h // 3, w // 3 : 2 * w // 3].astype(np.int16)
        assert (np.abs(centre - skin).sum(axis=2) < 40).mean() > 0.3  # a face, not noise
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=20)
