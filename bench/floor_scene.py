#!/usr/bin/env python3
"""floor_scene.py FAMILY < BASE_SCENE > SCENE: a tilesim scene (tilesim --print-scene) with its
floor replaced by one of the floor families the detector benchmark and tests use.

  speckled    tilesim's own floor: faint thin grout in strong speckle (unchanged)
  dark-grout  white tiles, 6 mm dark grout: the grid lines are the strongest edges
  checker     checkerboard tiles (dark squares as flat quadrilaterals over the floor), no grout
  dim         tilesim's floor under a third of the light (gain 0.33)
  mosaic      tiles of random brightness (+-50%), thin grout: the tile edges carry the grid

The checkerboard covers the area tilesim's random poses and their views reach (-5..35 m).
"""
import json
import sys


def main():
    family = sys.argv[1]
    s = json.load(sys.stdin)
    f = s["floor"]
    if family == "speckled":
        pass
    elif family == "dark-grout":
        f.update(tile_brightness=0.8, tile_variation=0.03, grout_width=0.006, grout_brightness=0.12,
                 speckle_amplitude=0.03, fleck_contrast=0.05)
    elif family == "checker":
        f.update(tile_brightness=0.78, tile_variation=0.02, grout_width=0.0, grout_brightness=0.78,
                 speckle_amplitude=0.03, fleck_contrast=0.04)
        px, py = s["grid"]["period_x"], s["grid"]["period_y"]
        ox, oy = s["grid"]["origin_x"], s["grid"]["origin_y"]
        lo, hi = -5.0, 35.0
        i0, i1 = int(lo / px) - 1, int(hi / px) + 1
        j0, j1 = int(lo / py) - 1, int(hi / py) + 1
        tarps = []
        for i in range(i0, i1):
            for j in range(j0, j1):
                if (i + j) % 2:
                    continue
                x0, y0 = ox + i * px, oy + j * py
                corners = [[x0, y0], [x0 + px, y0], [x0 + px, y0 + py], [x0, y0 + py]]
                tarps.append({"corners": corners, "brightness": 0.12, "wrinkle": 0.0, "seed": 1})
        s["tarps"] = tarps
    elif family == "dim":
        s["sensor"]["gain"] = 0.33
    elif family == "mosaic":
        f.update(tile_variation=0.5, grout_width=0.002, grout_brightness=0.5)
    else:
        sys.exit("floor_scene.py: unknown family " + family)
    json.dump(s, sys.stdout)


main()
