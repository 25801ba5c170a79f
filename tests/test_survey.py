"""Survey files: waypoints and tasks from CSV (separate task file or a tasks
column) and GeoJSON, projected into an OperationNetwork; and the errors."""
import json

import numpy as np
import pytest

from models.geo import LocalFrame
from models.scenario import ScenarioError
from models.survey import load_network, read_survey

FRAME = LocalFrame(-35.10, 138.42)
WPS = [("A", -35.100, 138.420, 10.0), ("B", -35.080, 138.450, 25.0), ("C", -35.060, 138.430, 40.0),
       ("D", -35.090, 138.470, 5.0)]


def write_csv(path, rows, header="name,lat,lon,depth"):
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


def expected_positions():
    lat = np.array([w[1] for w in WPS])
    lon = np.array([w[2] for w in WPS])
    x, y = FRAME.to_local(lat, lon)
    return np.column_stack([x, y, [w[3] for w in WPS]])


def test_csv_with_separate_task_file(tmp_path):
    wp = write_csv(tmp_path / "wp.csv", WPS, header="# survey of the gulf\nName, Latitude, Longitude, Depth_m")
    tasks = tmp_path / "tasks.csv"
    tasks.write_text("from,to,weight\nA,C,5\n2,4,3.5\n")  # names and 1-based numbers
    net = load_network(wp, FRAME, tasks_path=tasks, start="B", end=4)
    assert net.n == 4 and net.start == 1 and net.end == 3
    assert np.allclose(net.positions, expected_positions())
    assert net.positions[0, 0] == pytest.approx(0, abs=1e-6)  # A is the origin
    assert net.task[0, 2] and net.task[2, 0] and net.weights[0, 2] == 5
    assert net.task[1, 3] and net.weights[3, 1] == 3.5
    assert net.task.sum() == 4  # two undirected tasks
    assert net.weights[0, 1] == 1 and net.weights[0, 0] == 0  # no task: weight 1
    d = net.describe()
    assert d["start"] == 2 and {tuple(t["edge"]) for t in d["tasks"]} == {(1, 3), (2, 4)}


def test_csv_tasks_column_and_default_names(tmp_path):
    rows = [(w[1], w[2], w[3], t) for w, t in zip(WPS, ["3:5", "", "", "2:2; 1:7"])]
    wp = write_csv(tmp_path / "wp.csv", rows, header="lat,lon,depth,tasks")
    s = read_survey(wp)
    assert s.names == ["1", "2", "3", "4"]
    net = s.to_network(FRAME)
    assert net.start == 0 and net.end == 3
    assert net.weights[0, 2] == 5 and net.weights[3, 1] == 2 and net.weights[3, 0] == 7
    assert net.task.sum() == 6


def test_geojson_points_and_linestring_tasks(tmp_path):
    feats = [{"type": "Feature", "geometry": {"type": "Point", "coordinates": [w[2], w[1]]},
              "properties": {"name": w[0], "depth": w[3]}} for w in WPS[:3]]
    # the fourth waypoint's depth as a negated third coordinate
    feats.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": [WPS[3][2], WPS[3][1], -5.0]},
                  "properties": {"name": "D"}})
    feats.append({"type": "Feature", "geometry": {"type": "LineString",
                                                  "coordinates": [[138.420, -35.100], [138.430, -35.060]]},
                  "properties": {"weight": 6}})
    feats.append({"type": "Feature", "geometry": {"type": "LineString", "coordinates": [[0, 0], [0, 1]]},
                  "properties": {"weight": 2, "from": "B", "to": "D"}})
    feats.append({"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [0, 1]]]},
                  "properties": {}})
    p = tmp_path / "survey.geojson"
    p.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    with pytest.warns(UserWarning, match="Polygon"):
        net = load_network(p, FRAME, start="A", end="D")
    assert np.allclose(net.positions, expected_positions())
    assert net.weights[0, 2] == 6 and net.weights[1, 3] == 2 and net.task.sum() == 4
    assert net.end == 3


ERRORS = [
    ("name,lat,lon\nA,1,2\nB,1,3\n", "depth"),
    ("name,lat,lon,depth\nA,1,2,5\nB,1,x,5\n", "line 3"),
    ("name,lat,lon,depth\nA,1,2,5\nB,1,3,-5\n", "positive down"),
    ("name,lat,lon,depth\nA,95,2,5\nB,1,3,5\n", "latitude"),
    ("name,lat,lon,depth\nA,1,2,5\nA,1,3,5\n", "twice"),
    ("name,lat,lon,depth\nA,1,2,5\n", "at least 2"),
    ("name,lat,lon,depth,tasks\nA,1,2,5,B\nB,1,3,5,\n", "to:weight"),
    ("name,lat,lon,depth,tasks\nA,1,2,5,Z:3\nB,1,3,5,\n", "no waypoint named 'Z'"),
    ("name,lat,lon,depth,tasks\nA,1,2,5,A:3\nB,1,3,5,\n", "itself"),
    ("name,lat,lon,depth,tasks\nA,1,2,5,B:3\nB,1,3,5,A:1\n", "two tasks"),
]


@pytest.mark.parametrize("text,match", ERRORS)
def test_csv_errors_name_the_key(tmp_path, text, match):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ScenarioError, match=match) as e:
        read_survey(p, key="network.waypoints_file")
    assert e.value.key == "network.waypoints_file"


def test_other_errors(tmp_path):
    with pytest.raises(ScenarioError, match="not found"):
        read_survey(tmp_path / "none.csv")
    wp = write_csv(tmp_path / "wp.csv", WPS)
    (tmp_path / "t.csv").write_text("from,to,weight\nA,9,2\n")
    with pytest.raises(ScenarioError, match="t.csv line 2") as e:
        read_survey(wp, tasks_path=tmp_path / "t.csv")
    assert e.value.key == "network.tasks_file"
    with pytest.raises(ScenarioError, match="mission.start"):
        load_network(wp, FRAME, start="Q")
    (tmp_path / "x.txt").write_text("")
    with pytest.raises(ScenarioError, match="format"):
        read_survey(tmp_path / "x.txt")
    g = tmp_path / "far.geojson"
    feats = [{"type": "Feature", "geometry": {"type": "Point", "coordinates": [w[2], w[1]]},
              "properties": {"name": w[0], "depth": w[3]}} for w in WPS]
    feats.append({"type": "Feature", "geometry": {"type": "LineString",
                                                  "coordinates": [[138.420, -35.100], [138.4301, -35.060]]},
                  "properties": {"weight": 6}})
    g.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    with pytest.raises(ScenarioError, match="m from the nearest waypoint"):
        read_survey(g)
