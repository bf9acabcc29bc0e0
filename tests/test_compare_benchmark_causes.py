"""benchmark_compare.py sorts each missed planted move, re-aim and added item by where it was lost, from the
comparison's appliance rows: the inventory did not find the item or drew it mis-sized, too few of its points
registered, its registration slid, or it read under the level."""

from __future__ import annotations

import importlib.util
from pathlib import Path


def _bench():
    spec = importlib.util.spec_from_file_location(
        "benchmark_compare", Path(__file__).resolve().parents[1] / "scripts" / "benchmark_compare.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


BC = _bench()
TRUTH = [{"id": "P01", "type": "panel", "length_m": 1.9}, {"id": "P02", "type": "panel", "length_m": 1.4}]
MOVE = {"kind": "move", "appliance": "P01", "type": "panel", "from": [0.0, 2.4, 33.5], "to": [0.0, 2.4, 33.2]}
TURN = {"kind": "turn", "appliance": "P02", "type": "panel", "at": [2.4, 0.0, 33.5]}
ADD = {"kind": "add", "appliance": "D02", "type": "dish", "at": [2.0, 1.5, 19.6]}


def _row(ident, centre, length, tag="earlier", **kw):
    r = {"id": ident, "type": kw.pop("type", "panel"), "earlier_id": ident if tag == "earlier" else "",
         "later_id": ident if tag == "later" else "", "state": "measured", "change": "", "note": "",
         f"{tag}_centre": list(centre), f"{tag}_size_m": [length, 0.3, 0.12]}
    r.update(kw)
    return r


def _lost(rec, *rows):
    return BC.lost_where({"appliances": {"rows": list(rows)}}, rec, TRUTH)


def test_the_inventory_did_not_find_or_mis_sized_it():
    assert _lost(MOVE).startswith("inventory: the earlier inventory holds no such item")
    # only the later inventory has it: said so
    why = _lost(MOVE, _row("P04", [0.0, 2.4, 33.2], 1.9, tag="later"))
    assert why.startswith("inventory:") and "the later one does" in why
    # a box 1.28 m long for a 1.9 m panel (merged, cut): mis-sized, whatever the registration read
    assert _lost(MOVE, _row("P01", [0.0, 2.4, 33.6], 1.28, move_m=0.004, found_share=1.0)) == \
        "inventory: the earlier box 1.28 m long for 1.90 m"
    assert _lost(ADD, _row("D01", [2.0, 1.5, 23.6], 0.6, tag="later", type="dish")).startswith(
        "inventory: the later inventory holds no such item")


def test_the_comparison_s_own_causes():
    # found, but under 85 % of its points registered: no motion measured
    assert _lost(MOVE, _row("P01", [0.0, 2.4, 33.5], 1.85, state="not measured", found_share=0.78)).startswith(
        "not measured: not measured, 78 %")
    slid = _row("P01", [0.0, 2.4, 33.5], 1.85, move_m=0.0, found_share=0.9,
                note="its registration slid along its own shape without finding more of it: taken as unmoved")
    assert _lost(MOVE, slid).startswith("registration slid:")
    assert _lost(MOVE, _row("P01", [0.0, 2.4, 33.5], 1.85, move_m=0.012, found_share=1.0)) == \
        "under the level: read 1.2 cm (no change)"
    turned = _row("P02", [2.4, 0.0, 33.5], 1.4, found_share=1.0, move_m=0.003, azimuth_change_deg=2.98,
                  azimuth_sigma_deg=3.0, threshold_sigmas=3.98)
    assert _lost(TURN, turned) == "under the level: read +2.98 deg, level 11.94 deg"
    no_aim = _row("P02", [2.4, 0.0, 33.5], 1.4, state="not measured", found_share=0.7)
    assert _lost(TURN, no_aim).endswith("its aim not measured")
    # an item of another type at the place is no row of it
    assert _lost(TURN, _row("R01", [2.4, 0.0, 33.5], 0.4, type="rru")).startswith("inventory:")


def test_the_causes_table_counts_each_cause_per_kind():
    results = [{"lost": {"moved": "inventory: x", "re-aimed": "under the level: y"}},
               {"lost": {"re-aimed": "under the level: z", "added": "inventory: w"}}, {"lost": {}}]
    table = BC.causes_table(results).splitlines()
    assert table[0].startswith("| lost where | moved (missed) | re-aimed (missed) | added (missed) |")
    assert "| inventory | 1 | 0 | 1 |" in table and "| under the level | 0 | 2 | 0 |" in table


def test_the_cases_lines_leave_the_noise_kinds_as_they_are(monkeypatch, capsys):
    # each case's 'lost' lines once reused the loop's name for the noise kind: the next case ran kind 'added'
    asked = []

    def run_case(preset, seed, kind, *args):
        asked.append(kind)
        return {"found": {"added": False}, "lost": {"added": "inventory: none there"}, "unchanged_false": [],
                "changed_false": [], "replaced_false": [], "seconds": {"changed": 1.0}, "preset": preset,
                "seed": seed, "kind": kind}

    monkeypatch.setattr(BC, "run_case", run_case)
    assert BC.main(["--presets", "default", "--seeds", "0", "1", "--kinds", "drone", "blurred"]) == 0
    assert asked == ["drone", "drone", "blurred", "blurred"]
    assert "    added lost -- inventory: none there" in capsys.readouterr().out
