"""Survey areas from GIS files: GeoJSON and shapefiles in any CRS give the same
polygon in the local frame (and the same lawnmower pattern); per-area values
from the table and the features' properties; bad files, CRS and values refused
with exit 2 naming the key."""
import json
import math

import numpy as np
import pyogrio.raw
import pyproj
import pytest
import shapely

from mission.console import EXIT_BAD_INPUT, guarded
from models.errors import ScenarioError
from models.geo import LocalFrame
from models.lawnmower import lawnmower
from models.survey_areas import compass_to_math, read_survey_areas, survey_area
from models.vehicle import VehicleLimits

FRAME = LocalFrame(-35.15, 137.70)  # the default scenario's origin
#: a survey polygon with a hole, in local metres, and the same in lon/lat
LOCAL = shapely.Polygon([(1000, 1000), (2600, 1200), (2500, 2100), (1100, 1900)],
                        holes=[[(1700, 1400), (1900, 1400), (1900, 1600), (1700, 1600)]])
TABLE = {"spacing_m": 80.0, "depth_m": 20.0, "weight": 4.0}


def lonlat(geom):
    return shapely.transform(geom, lambda c: np.column_stack(FRAME.to_geo(c[:, 0], c[:, 1])[::-1]))


def projected(geom, epsg):
    to = pyproj.Transformer.from_crs("EPSG:4326", epsg, always_xy=True)
    return shapely.transform(lonlat(geom), lambda c: np.column_stack(to.transform(c[:, 0], c[:, 1])))


def write_geojson(path, geoms, props=None, crs=None):
    feats = [{"type": "Feature", "geometry": json.loads(shapely.to_geojson(g)),
              "properties": (props or [{}] * len(geoms))[i]} for i, g in enumerate(geoms)]
    doc = {"type": "FeatureCollection", "features": feats}
    if crs:
        doc["crs"] = {"type": "name", "properties": {"name": crs}}
    path.write_text(json.dumps(doc))
    return path


def write_shapefile(path, geom, crs):
    pyogrio.raw.write(path, shapely.to_wkb([geom]), [np.array(["bay"], dtype=object)], ["name"],
                      geometry_type="Polygon", crs=crs, driver="ESRI Shapefile")
    return path


def same_polygon(a, b) -> bool:
    """The same polygon within 1 mm, whatever the rings' orientation and first vertex (a shapefile
    stores exteriors clockwise)."""
    return a.hausdorff_distance(b) < 1e-3 and a.symmetric_difference(b).area < 1.0


def pattern_points(area):
    built = lawnmower(area, x_range=(0, 10000), y_range=(0, 10000), vehicle=VehicleLimits(), current_speed=0.3)
    return np.concatenate([p.points for p in built.patterns])


def test_geojson_wgs84_and_projected_files_give_the_same_pattern(tmp_path):
    wgs = read_survey_areas(write_geojson(tmp_path / "a.geojson", [lonlat(LOCAL)]), FRAME, defaults=TABLE)
    utm = read_survey_areas(write_geojson(tmp_path / "utm.geojson", [projected(LOCAL, "EPSG:32754")],
                                          crs="urn:ogc:def:crs:EPSG::32754"), FRAME, defaults=TABLE)
    shp = read_survey_areas(write_shapefile(tmp_path / "mga.shp", projected(LOCAL, "EPSG:28354"), "EPSG:28354"),
                            FRAME, defaults=TABLE)
    for areas in (wgs, utm, shp):
        (a,) = areas
        assert a.weight == 4.0 and a.spacing_m == 80.0 and a.depth_m == 20.0 and a.line_angle is None
        assert len(a.geometry.interiors) == 1
        # the vertices land where they were drawn (GDA94 is WGS84 to within PROJ's null transformation)
        assert same_polygon(a.geometry, LOCAL)
    assert shp[0].name == "bay" and wgs[0].name == "a-1"
    ref = pattern_points(wgs[0])
    for other in (utm[0], shp[0]):
        P = pattern_points(other)
        assert P.shape == ref.shape and np.allclose(P, ref, atol=1e-3)


def test_feature_properties_override_the_table_and_multipolygons(tmp_path):
    two = shapely.MultiPolygon([shapely.box(1000, 1000, 1500, 1400), shapely.box(3000, 1000, 3400, 1600)])
    path = write_geojson(tmp_path / "areas.geojson", [lonlat(LOCAL), lonlat(two)],
                         props=[{"name": "north bay", "weight": 9, "orientation_deg": 0},
                                {"spacing_m": "50", "altitude_m": None, "colour": "red"}])
    a, b = read_survey_areas(path, FRAME, key="survey_areas[1]", defaults=TABLE)
    assert (a.name, a.weight, a.spacing_m) == ("north bay", 9.0, 80.0)
    assert a.line_angle == pytest.approx(math.pi / 2)  # compass 0 (north) is +y
    assert (b.name, b.weight, b.spacing_m, b.geometry.geom_type) == ("areas-2", 4.0, 50.0, "MultiPolygon")
    assert b.key.startswith("survey_areas[1].path (feature 2)")


def test_compass_orientation_converts_at_the_edge():
    assert compass_to_math(0) == pytest.approx(math.pi / 2)
    assert compass_to_math(90) == pytest.approx(0.0)
    assert compass_to_math(45) == pytest.approx(math.pi / 4)
    assert compass_to_math(135) == pytest.approx(compass_to_math(315)) == pytest.approx(3 * math.pi / 4)
    north = survey_area("n", shapely.box(0, 0, 1000, 400), {**TABLE, "orientation_deg": 0}, "k")
    built = lawnmower(north, x_range=(-5000, 5000), y_range=(-5000, 5000), vehicle=VehicleLimits())
    for line in built.patterns[0].lines:  # every survey line runs north-south
        assert abs(line[-1, 0] - line[0, 0]) < 1e-6 and abs(line[-1, 1] - line[0, 1]) > 100


def test_auto_orientation_follows_the_longest_axis():
    rect = shapely.affinity.rotate(shapely.box(0, 0, 3000, 600), 30, origin=(0, 0))
    area = survey_area("r", rect, TABLE, "k")
    built = lawnmower(area, x_range=(-5000, 5000), y_range=(-5000, 5000), vehicle=VehicleLimits())
    assert built.line_angle == pytest.approx(math.radians(30))
    assert len(built.patterns[0].lines) == math.ceil(600 / 80)


BAD = [
    ("missing", lambda p: p / "nope.geojson", {}, "survey_areas.path", "file not found"),
    ("not gis", lambda p: (p / "x.geojson").write_text("hello") and p / "x.geojson", {}, "survey_areas.path",
     "cannot read"),
    ("no features", lambda p: write_geojson(p / "e.geojson", []), {}, "survey_areas.path", "no features"),
    ("a point", lambda p: write_geojson(p / "pt.geojson", [shapely.Point(137.8, -35.1)]), {},
     "survey_areas.path (feature 1)", "must be a Polygon"),
    ("self-crossing", lambda p: write_geojson(p / "bow.geojson", [lonlat(shapely.Polygon(
        [(0, 0), (1000, 1000), (1000, 0), (0, 1000)]))]), {}, "survey_areas.path (feature 1)", "not valid"),
    ("bad spacing", lambda p: write_geojson(p / "a.geojson", [lonlat(LOCAL)]), {"spacing_m": -5},
     "survey_areas.spacing_m", "must be in"),
    ("bad property", lambda p: write_geojson(p / "a.geojson", [lonlat(LOCAL)], props=[{"name": "Bay", "weight": "x"}]),
     {}, "survey_areas.path (feature 1 'Bay').weight", "must be a number"),
    ("bad orientation", lambda p: write_geojson(p / "a.geojson", [lonlat(LOCAL)]), {"orientation_deg": "east"},
     "survey_areas.orientation_deg", "'auto' or compass degrees"),
    ("depth and altitude", lambda p: write_geojson(p / "a.geojson", [lonlat(LOCAL)]), {"altitude_m": 10},
     "survey_areas.path (feature 1).depth_m", "exactly one of"),
    ("unknown key", lambda p: write_geojson(p / "a.geojson", [lonlat(LOCAL)]), {"swath": 10},
     "survey_areas.swath", "unknown key"),
]


@pytest.mark.parametrize("name,make,extra,key,text", BAD, ids=[b[0] for b in BAD])
def test_bad_files_and_values_name_the_key(tmp_path, name, make, extra, key, text):
    path = make(tmp_path)
    with pytest.raises(ScenarioError) as err:
        read_survey_areas(path, FRAME, defaults={**TABLE, **extra})
    assert err.value.key == key and text in str(err.value) and "\n" not in str(err.value)


def test_crs_missing_or_unknown_is_refused_and_exits_2(tmp_path, capsys):
    shp = write_shapefile(tmp_path / "mga.shp", projected(LOCAL, "EPSG:28354"), "EPSG:28354")
    (tmp_path / "mga.prj").unlink()  # a shapefile without its .prj has no CRS
    with pytest.raises(ScenarioError, match="no coordinate reference system.*crs"):
        read_survey_areas(shp, FRAME, defaults=TABLE)
    (a,) = read_survey_areas(shp, FRAME, defaults=TABLE, crs="EPSG:28354")  # given by the scenario
    assert same_polygon(a.geometry, LOCAL)
    code = guarded(lambda _: read_survey_areas(shp, FRAME, defaults=TABLE, crs="EPSG:99999999"), None)
    err = capsys.readouterr().err.strip()
    assert code == EXIT_BAD_INPUT and err.startswith("synchron: error: survey_areas.crs: unknown coordinate")
    assert "\n" not in err


def test_values_the_vehicle_or_the_water_cannot_fly_are_refused(tmp_path):
    veh = VehicleLimits(depth_range=(0.0, 50.0))
    box = dict(x_range=(0, 10000), y_range=(0, 10000), vehicle=veh)
    with pytest.raises(ScenarioError, match="outside the vehicle's depth band") as err:
        lawnmower(survey_area("d", LOCAL, {**TABLE, "depth_m": 80}, "survey_areas[0]"), **box)
    assert err.value.key == "survey_areas[0].depth_m"
    with pytest.raises(ScenarioError, match="needs a bathymetry") as err:
        lawnmower(survey_area("d", LOCAL, {"spacing_m": 80, "altitude_m": 10}, "survey_areas[0]"), **box)
    assert err.value.key == "survey_areas[0].altitude_m"
    with pytest.raises(ScenarioError, match="lines across the area") as err:
        lawnmower(survey_area("d", shapely.box(0, 0, 9000, 9000), {**TABLE, "spacing_m": 1}, "survey_areas[0]"),
                  **box)
    assert err.value.key == "survey_areas[0].spacing_m"
    with pytest.raises(ScenarioError, match="no navigable water") as err:
        lawnmower(survey_area("d", shapely.box(20000, 0, 21000, 900), TABLE, "survey_areas[0]"), **box)
    assert err.value.key == "survey_areas[0]"
