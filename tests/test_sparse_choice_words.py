"""The quality sentence of a sparse cloud's lattice (towerskel.core.sparse.choice_words, structure_quality): the
chosen lattice changed after the choice (members the points do not back left out raised its score and cut its
legs), counts of one, and which points its spacing is measured on."""

from __future__ import annotations

import numpy as np

from towerskel.core.lattice import Lattice
from towerskel.core.sparse import choice_words


def _lattice():
    return Lattice(np.array([[0, 0, 0], [0, 0, 10.0]]), np.array([[0, 1]]), edge_class=["leg"])


def _choice():
    """A choice as structure_clean stores it once the chosen ``framed`` lattice lost members after the choice:
    its figures as drawn (score 0.81, legs 0.233 of the body: no four legs) with those it was chosen by."""
    return {"chosen": "framed", "tolerance_m": 0.22,
            "candidates": {
                "traced": {"score": 0.82, "support": 0.83, "coverage": 0.81, "legs": 0.1, "four_legs": False},
                "framed": {"score": 0.81, "support": 0.9, "coverage": 0.74, "legs": 0.233, "four_legs": False,
                           "score_chosen_by": 0.72, "four_legs_when_chosen": True, "legs_when_chosen": 0.31},
                "structure": {"score": 0.26, "support": 0.37, "coverage": 0.2, "legs": 0.9, "four_legs": True},
                "voxel": {"score": 0.59, "support": 0.72, "coverage": 0.5, "legs": 0.0, "four_legs": False}}}


def test_the_chosen_lattice_is_compared_and_both_its_scores_are_said():
    text = choice_words(_choice())
    compared, _, left = text.partition("not compared")
    assert "framed 0.72 when chosen (0.81 as drawn), structure 0.26" in compared
    assert compared.index("framed") < compared.index("structure 0.26")  # ranked by the score it was chosen by
    assert "framed" not in left.split(";")[0]  # never listed among those not compared
    assert "traced 0.82" in left and "voxel 0.59" in left
    assert "90 % of its length as drawn" in text  # support and coverage: the lattice drawn
    assert "0.23 of the body, 0.31 when chosen" in text


def test_a_chosen_lattice_unchanged_after_the_choice_is_said_once():
    ch = _choice()
    f = ch["candidates"]["framed"]
    for k in ("score_chosen_by", "four_legs_when_chosen", "legs_when_chosen"):
        f.pop(k)
    f.update(four_legs=True, score=0.77, legs=0.31)
    text = choice_words(ch)
    assert "framed 0.77 (" not in text and "framed 0.77" in text and "when chosen" not in text
    assert "as drawn" not in text


def test_counts_of_one_are_said_in_the_singular():
    from towerskel.core.cloud import PointCloud
    from towerskel.core.sparse import structure_quality
    from towerskel.core.sparse.fit import fitted_mask

    lat = _lattice()
    lat.meta["lattice_choice"] = {
        "chosen": "traced", "spacing_m": 0.15, "tolerance_m": 0.4, "wire_members_left_out": {"members": 1},
        "candidates": {"traced": {"score": 0.9, "support": 0.9, "coverage": 0.9}}}
    lat.meta["inferred_needed"] = {"left_out": 1, "left_out_m": 2.0, "kept_line_gaps": 0, "kept_to_joints": 0,
                                   "kept_links": 0}
    text = structure_quality({"verdict": "ok", "verdict_text": ""}, lat)["verdict_text"]
    assert "; 1 member the points do not back left out" in text and "; 1 member along wires" in text
    lat.meta["lattice_choice"]["wire_members_left_out"]["members"] = 2
    assert "; 2 members along wires" in structure_quality({"verdict": "ok"}, lat)["verdict_text"]
    rng = np.random.default_rng(0)
    xyz = np.c_[rng.uniform(-1, 1, (400, 2)), rng.uniform(0, 20, 400)]
    exclude = np.zeros(400, dtype=bool)
    exclude[7] = True
    assert fitted_mask(PointCloud(xyz), None, exclude)[1].endswith(", 1 point of wires left out")


def test_the_sentences_spacing_says_which_points_it_is_measured_on():
    from towerskel.core.sparse import structure_quality

    lat = _lattice()
    lat.meta["lattice_choice"] = {
        "chosen": "traced", "spacing_m": 0.17, "cloud_spacing_m": 0.132, "points_measured": 1234,
        "tolerance_m": 0.4, "candidates": {"traced": {"score": 0.9, "support": 0.9, "coverage": 0.9}}}
    text = structure_quality({"verdict": "ok"}, lat)["verdict_text"]
    assert "point spacing 0.17 m on the 1,234 points the lattices were judged on; 0.13 m on all the cloud's" in text
    lat.meta["lattice_choice"]["cloud_spacing_m"] = 0.171
    assert "all the cloud's" not in structure_quality({"verdict": "ok"}, lat)["verdict_text"]
