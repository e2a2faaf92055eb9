"""Show files (pixelsand_ros.show): a good one read into its events, a bad one refused before
anything plays, naming the event and what is accepted (the node's own checks for parameters)."""

import pytest

from pixelsand_ros.show import Event, load_show, parse_show


def test_a_show_is_read_into_its_events_in_time_order():
    show = parse_show({"node": "/robot1/sand", "events": [
        {"at": 0, "set": {"explosion_strength": 1500, "gravity": [0, 150.5], "emitters.pour.rate": 0}},
        {"at": 1.5, "explosion": {"x": 10, "y": 20}},
        {"at": 1.5, "force": {"x": 1.0, "y": -2.0, "frame_id": "map"}},
        {"at": 2, "pause": True}, {"at": 3, "reset": True}, {"at": 4, "scene": "fireworks"}]})
    assert show.node == "/robot1/sand"
    assert [e.action for e in show.events] == ["set", "explosion", "force", "pause", "reset", "scene"]
    assert show.events[1] == Event(1.5, "explosion", {"x": 10.0, "y": 20.0, "strength": 0.0, "frame_id": ""})
    assert show.events[2].value["frame_id"] == "map"


@pytest.mark.parametrize("events, says", [
    ([{"set": {"rate": 10.0}}], "`at:`"),
    ([{"at": -1, "pause": True}], "≥ 0"),
    ([{"at": float("nan"), "pause": True}], "finite"),
    ([{"at": 2, "pause": True}, {"at": 1, "pause": False}], "time order"),
    ([{"at": 0, "pause": True, "reset": True}], "one thing"),
    ([{"at": 0, "dance": True}], "one thing"),
    ([{"at": 0, "set": {"nope": 1}}], "no parameter 'nope'"),
    ([{"at": 0, "set": {"emitters.pour.size": 1}}], "no parameter 'emitters.pour.size'"),
    ([{"at": 0, "set": {"emitters.pour.rate": -5.0}}], "emitters.pour.rate must be in"),
    ([{"at": 0, "set": {"width": 64}}], "width is read-only"),
    ([{"at": 0, "set": {"scene": "fireworks"}}], "an event of its own"),
    ([{"at": 0, "scene": "fireworx"}], "unknown scene 'fireworx'"),
    ([{"at": 0, "scene": 5}], "scene"),
    ([{"at": 0, "set": {"rate": 1e6}}], "rate"),
    ([{"at": 0, "set": {"gravity": [0.0]}}], "gravity"),
    ([{"at": 0, "set": {}}], "parameter: value"),
    ([{"at": 0, "explosion": {"x": 1}}], "x, y"),
    ([{"at": 0, "explosion": {"x": 1, "y": float("inf")}}], "y must be a finite number"),
    ([{"at": 0, "explosion": {"x": 1, "y": 2, "strength": -5}}], "strength must be in"),
    ([{"at": 0, "force": {"x": 1, "y": 2e9}}], "within ±1e+09"),
    ([{"at": 0, "force": {"x": 1, "y": 2, "z": 3}}], "x, y"),
    ([{"at": 0, "pause": "yes"}], "true or false"),
    ([{"at": 0, "reset": False}], "reset: true"),
])
def test_a_bad_event_is_refused_naming_it(events, says):
    with pytest.raises(ValueError, match="events\\[") as err:
        parse_show({"events": events})
    assert says in str(err.value), err.value


@pytest.mark.parametrize("data", [[], {"events": {}}, {"events": [], "extra": 1}, {"node": 5, "events": []}])
def test_a_bad_show_is_refused(data):
    with pytest.raises(ValueError, match="show"):
        parse_show(data)


def test_a_show_file_is_read_strictly(tmp_path):
    (tmp_path / "twice.yaml").write_text("events: []\nevents: []\n")
    with pytest.raises(ValueError, match="twice.yaml"):
        load_show(tmp_path / "twice.yaml")
    with pytest.raises(ValueError, match="does not exist"):
        load_show(tmp_path / "missing.yaml")


def test_the_shipped_show_is_good():
    from pathlib import Path
    show = load_show(Path(__file__).resolve().parents[1] / "config" / "shows" / "demo.yaml")
    assert len(show.events) >= 5


def test_the_cli_checks_a_file_and_refuses_a_bad_one_in_one_line(tmp_path, capsys):
    from pixelsand_ros.cli import main
    good, bad = tmp_path / "good.yaml", tmp_path / "bad.yaml"
    good.write_text("events: [{at: 1, pause: true}]\n")
    bad.write_text("events: [{at: 1, set: {width: 10}}]\n")
    assert main(["show", str(good), "--check"]) == 0 and "pause True" in capsys.readouterr().out
    assert main(["show", str(bad)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pixelsand: error:") and "width is read-only" in err[0]
