"""The evidence's two lists in real headless Blender (review_scenarios.py): the missed candidates as an object of
edges to keep (join) or delete, the unbacked members selectable by an edge attribute."""

from blender_helpers import HERE, run_scenario

REVIEW_SCENARIOS = HERE / "review_scenarios.py"


def test_missed_candidates_object_joins_and_unbacked_members_are_marked(tmp_path):
    info = run_scenario("candidates_object_and_unbacked_members", tmp_path, script=REVIEW_SCENARIOS, timeout=600)
    assert info["candidates"] == 1 and info["unbacked"] == 1
