#!/usr/bin/env python3
"""How often the scale search runs and what it costs: every pair of a set matched with the
search off and on (same process, which runs first alternating per pair), counting the pairs searched and the pairs a
downscaled candidate won (also of those whose matches as given number fewer than 16, the
pairs the gate calls off scale for their count alone), and the median on/off time ratio.

usage: scale_search_study.py WEIGHTS SET [SET ...]
  SET: a generated homography set (homographies.txt) or a folder of images (consecutive pairs,
  i-(i+1) and i-(i+2), as a sequence's pairs)."""
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "build" / "python"))
import cgmatch  # noqa: E402


def pairs_of(folder):
    folder = Path(folder)
    listing = folder / "homographies.txt"
    if listing.exists():
        rows = [line.split() for line in listing.read_text().splitlines() if line and not line.startswith("#")]
        return [(folder / r[0], folder / r[1]) for r in rows]
    images = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
    return [(images[i], images[j]) for i in range(len(images)) for j in (i + 1, i + 2) if j < len(images)]


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    weights = sys.argv[1]
    off = cgmatch.Matcher(weights=weights, scale_search=[1])
    on = cgmatch.Matcher(weights=weights)
    print(on.describe())
    print(f"{'set':40s} {'pairs':>5s} {'searched':>8s} {'won':>4s} {'few searched':>12s} {'few won':>7s} "
          f"{'time on/off (median)':>21s}")
    for folder in sys.argv[2:]:
        searched = won = few_searched = few_won = 0
        ratios = []
        pairs = pairs_of(folder)
        for i, (a_path, b_path) in enumerate(pairs):
            a = cv2.imread(str(a_path), cv2.IMREAD_GRAYSCALE)
            b = cv2.imread(str(b_path), cv2.IMREAD_GRAYSCALE)
            seconds = {}
            # Which runs first alternates from pair to pair: the second call of a pair runs warmer.
            for name in (("off", "on") if i % 2 == 0 else ("on", "off")):
                start = time.perf_counter()
                result = (off if name == "off" else on).match(a, b)
                seconds[name] = time.perf_counter() - start
                if name == "on":
                    r = result
                else:
                    as_given = len(result["scores"])
            t_on, t_off = seconds["on"], seconds["off"]
            searched += r["scale_searched"]
            won += r["relative_scale"] != 1
            if as_given < 16:
                few_searched += r["scale_searched"]
                few_won += r["relative_scale"] != 1
            ratios.append(t_on / t_off)
        print(f"{str(folder)[-40:]:40s} {len(pairs):5d} {searched:8d} {won:4d} {few_searched:12d} {few_won:7d} "
              f"{np.median(ratios):21.2f}")


if __name__ == "__main__":
    main()
