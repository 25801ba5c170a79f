"""The route an export carries: the thinned flown path of every leg, or the waypoints only."""
from __future__ import annotations

from mission.exporters.common import ExportError, Mission, Route, RouteLeg
from mission.exporters.thinning import thin_path

__all__ = ["build_route"]


def build_route(m: Mission, *, waypoints_only: bool = False, tolerance_m: float = 2.0, problems=None,
                min_spacing_m: float = 0.0) -> Route:
    """The route of ``m``.

    Dense (the default): the first leg goes to the first flown sample, then
    each flown leg's path thinned to ``tolerance_m`` (m) with its points at
    least ``min_spacing_m`` (m, horizontally) apart by
    :func:`mission.exporters.thinning.thin_path`, judged by the path verdict
    when ``problems`` (``problem(samples, t0) -> PathProblem``) is given; the
    waypoints (leg ends) are always kept; a leg that flew a survey pattern
    carries it like any flown path (and its record's survey dict).
    ``waypoints_only``: one leg per waypoint of the sequence (straight lines
    between them), but a survey leg: the pattern is the leg, so it carries
    its flown path thinned to ``tolerance_m``.
    """
    speeds = {k: v for k, v in enumerate(m.leg_speeds) if v is not None}  # the planners' speeds (issue 28)
    if waypoints_only:
        first = m.waypoints[m.sequence[0]]
        by_edge = {(i, j): speeds.get(k) for k, (i, j, _, _) in enumerate(m.legs)}
        legs = [RouteLeg(f"to waypoint {m.sequence[0] + 1}", first[None, :], profile=first[None, :],
                         speed_m_s=next(iter(speeds.values()), None))]
        surveyed = {(i, j): (p, m.surveys[k]) for k, (i, j, p, _) in enumerate(m.legs) if k in m.surveys
                    and len(p) >= 2}
        for a, b in zip(m.sequence[:-1], m.sequence[1:]):
            path, survey = surveyed.get((a, b), (None, None))
            if path is None:
                points, profile = m.waypoints[b][None, :], m.waypoints[[a, b]]
            else:
                points, profile = thin_path(path, tolerance_m, min_spacing_m=min_spacing_m).points[1:], path
            legs.append(RouteLeg(_label(a, b, survey), points, survey, profile, by_edge.get((a, b))))
        return Route(legs, dense=False)
    flown = [(k, i, j, p, t) for k, (i, j, p, t) in enumerate(m.legs) if len(p) >= 2]
    if not flown:
        raise ExportError("the record's legs have no path samples to export; use --waypoints-only for the "
                          "waypoints alone")
    k0, i0, j0, path0, _ = flown[0]
    route = Route([RouteLeg(f"to the start of leg {i0 + 1}-{j0 + 1}", path0[:1], profile=path0[:1],
                            speed_m_s=speeds.get(k0))], dense=True, tolerance_m=float(tolerance_m),
                  min_spacing_m=float(min_spacing_m))
    for k, i, j, path, times in flown:
        t0 = float(times[0]) if len(times) else 0.0
        th = thin_path(path, tolerance_m, problems(path, t0) if problems is not None else None,
                       min_spacing_m=min_spacing_m)
        survey = m.surveys.get(k)
        route.legs.append(RouteLeg(_label(i, j, survey), th.points[1:], survey, path, speeds.get(k)))
        route.samples += len(path)
        route.points += len(th.points) - 1
        route.added_back += th.added_back
        route.max_deviation_m = max(route.max_deviation_m, th.max_deviation_m)
        route.verdict.append(th.verdict)
    route.points += 1
    return route



def _label(i: int, j: int, survey: dict | None) -> str:
    """A leg's label: its edge (1-based), and the survey pattern it flies."""
    return f"leg {i + 1}-{j + 1}" + (f" (survey {survey.get('area', '?')} #{survey.get('pattern', '?')})"
                                     if survey else "")
