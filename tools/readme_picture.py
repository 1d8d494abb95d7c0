"""Make the README picture: frames of the demo run side by side.

.venv/bin/python tools/readme_picture.py runs/demo docs/demo.png
"""

from __future__ import annotations

import sys

import imageio_ffmpeg
import matplotlib.pyplot as plt
import numpy as np


def main(run_dir: str, out: str, times=(1.2, 1.5, 1.8, 2.2)) -> None:
    reader = imageio_ffmpeg.read_frames(f"{run_dir}/video.mp4")
    meta = next(reader)
    w, h = meta["size"]
    frames = [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in reader]
    fps = meta["fps"]
    pick = [frames[min(int(round(t * fps)), len(frames) - 1)] for t in times]
    plt.imsave(out, np.concatenate(pick, axis=1))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
