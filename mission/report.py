"""Mission records for people: the paper's Table 2 as text, its legend, and the plots.

- :func:`table2` prints every route plan (M_SEQ, N_Tsk, W_M, Valid, MC, T_CPU,
  T_M, T_Total) with how its search ended, followed by its legs (PP, E_G,
  viol, path C, T_CPU, T_path, T_eps, over, T_left, FM_re); a mission on a
  battery in Wh adds E_M, E_Total to the route-plan rows and E_path, E_eps,
  E_over, E_left, v to the legs (:data:`ENERGY_COLUMNS`);
- :func:`table2_legend` defines every column with its unit and every label
  (printed under the table by ``synchron run`` unless ``--quiet``);
- :func:`replan_rule`: the re-plan rule with the record's tolerances;
- :func:`summary_line`: the outcome in one or two lines, with how the
  weight is made (:func:`weight_made`);
- the pictures live in :mod:`mission.figures` (re-exported here:
  :func:`plot_mission`, :func:`plot_time_management`,
  :func:`plot_leg_adaptation`).

Records are read with ``.get`` where the key may be missing: per route plan
``stopped_by`` ("converged", "work_budget", "wall_clock", ...), ``optimal``
(True / False / None = unknown) and ``gap``; per mission ``route_cut`` and
``route_cut_reason``. Without them the planner's status is shown as it is.
"""
from __future__ import annotations

import math
import textwrap

from mission.figures import plot_leg_adaptation, plot_mission, plot_time_management

__all__ = ["table2", "table2_legend", "table2_markdown", "summary_line", "weight_made", "replan_rule",
           "survey_summary", "search_outcome", "plot_mission", "plot_time_management", "plot_leg_adaptation",
           "TABLE2_COLUMNS", "ENERGY_COLUMNS"]

#: (column, unit, definition) of Table 2, in print order: route-plan rows, then leg rows
TABLE2_COLUMNS = (
    ("M_SEQ-k", "", "the k-th route plan (TOM-P): its waypoint sequence from the waypoint it was planned at"),
    ("N_Tsk", "count", "tasks (weighted edges) on the planned route"),
    ("W_M", "weight", "weight the route would collect (W_M's rule): each task's weight, and 1 for each edge "
                      "without a task (edges already flown are not used again)"),
    ("Valid", "1/0", "1 when TOM-P found a route to the destination that fits the battery: with the risk guard "
                     "(the default), P_home >= 1 - risk by the exact check of its members; with the reserve "
                     "guard, T_M <= T_Total / (1 + reserve)"),
    ("MC", "-", "mission cost (eq. 17): |T_M - T_Total| / T_Total + 1 / W_M (+ 10 x the relative overrun when "
                "T_M > T_Total); lower is better"),
    ("T_CPU", "s", "CPU time of the planner calls: route row, TOM-P's call; leg row, every LOP-P plan of the leg "
                   "(its first plan and each re-plan)"),
    ("T_M", "s", "the route's expected time: the sum of its legs' T_eps"),
    ("T_Total", "s", "time left in the battery when the route was planned (the T_left of the leg before)"),
    ("E_M", "Wh", "on a battery in Wh only: the route's expected energy, the sum of its legs' E_eps (the route is "
                  "planned within E_Total, and T_Total is '-')"),
    ("E_Total", "Wh", "on a battery in Wh only: energy left in the battery when the route was planned"),
    ("P_home", "-", "the estimated probability of reaching the destination with the route (its rest taking no "
                    "longer than T_Total; docs/risk.md), floored to 4 decimals; the risk guard keeps it at least "
                    "1 - risk"),
    ("T_q", "s", "the quantile used: the route's time not exceeded with probability 1 - risk (so T_q <= T_Total "
                 "exactly when P_home >= 1 - risk)"),
    ("K", "count", "plausible truths of the current (ensemble members) the estimate was made with"),
    ("PP", "", "leg number within the route plan (a LOP-P leg)"),
    ("E_G", "", "the leg's edge: from-to waypoint numbers"),
    ("viol", "m", "violation of the track flown, judged in the truth without the planners' margins: the eq. 15 "
                  "terms summed over the leg (metres of path weighted by how badly they break a limit); 0: no "
                  "limit broken"),
    ("path C", "s", "cost of the track flown (eq. 15, in the truth): T_path + 1000 s x viol; equal to T_path "
                    "when viol is 0"),
    ("T_path", "s", "time the vehicle took over the leg in the true current, from its start to its end (holds and "
                    "safe fallbacks included)"),
    ("T_eps", "s", "the leg's expected time when its route was planned: TOM-P's estimate of the edge (a leg home "
                   "begun mid-leg: LOP-P's planned time)"),
    ("over", "%", "overrun (T_path - T_eps) / T_eps; the route is re-planned when the leg took longer than the "
                  "re-plan rule allows (printed under the table)"),
    ("T_left", "s", "time left in the battery after the leg: T_Total of its route plan less the T_path of the "
                    "plan's legs so far"),
    ("FM_re", "", "1: TOM-P re-planned the route at the leg's end, because the leg overran (the re-plan rule) or "
                  "the rest of the route no longer fitted the battery (the risk guard: P_home below 1 - risk; the "
                  "reserve guard: short of its reserve); 0: no re-plan; done: the destination; turn: the battery "
                  "guard diverted the vehicle during the leg; rejoin: the leg from there to a waypoint near it, "
                  "where TOM-P plans the route again; home: a planned leg to the destination after the route "
                  "was cut (from a waypoint, or from where the vehicle was diverted when no waypoint near it led "
                  "to a task that fits; from a waypoint, the fastest way may take several legs); empty: the "
                  "battery ran out on the leg"),
    ("E_path", "Wh", "on a battery in Wh only: energy the leg drew in the truth (every stretch at its "
                     "through-water speed, holds at the station-keeping speed)"),
    ("E_eps", "Wh", "on a battery in Wh only: TOM-P's expected energy for the leg (at the speeds LOP-P's "
                    "objective chooses)"),
    ("E_over", "%", "on a battery in Wh only: energy overrun (E_path - E_eps) / E_eps; it decides the re-plan "
                    "(the re-plan rule on energy)"),
    ("E_left", "Wh", "on a battery in Wh only: energy left in the battery after the leg (T_left is then '-')"),
    ("v", "m/s", "on a battery in Wh only: the leg's mean through-water speed (time-weighted)"),
)

#: the columns only a mission on a battery in Wh prints (issue 28): after T_Total on the route-plan row, after
#: FM_re on the leg row
ENERGY_COLUMNS = tuple(c for c in TABLE2_COLUMNS if c[0] in ("E_M", "E_Total", "E_path", "E_eps", "E_over", "E_left",
                                                              "v"))


def replan_rule(rec: dict | None = None) -> str:
    """The re-plan rule in words, with the record's tolerances (``replan_rule``;
    the keys' names without a record) and, with a record, how many re-plans
    each cause made."""
    rule = (rec or {}).get("replan_rule")
    if rule is None:
        text = "T_path > T_eps x (1 + mission.overrun_tolerance) + mission.overrun_tolerance_s"
    else:
        share, sec = float(rule.get("overrun_tolerance", 0.0)), float(rule.get("overrun_tolerance_s", 0.0))
        text = (f"T_path > T_eps x (1 + {100 * share:g} %) + {sec:g} s (mission.overrun_tolerance = {share:g}, "
                f"mission.overrun_tolerance_s = {sec:g})")
    text = (f"TOM-P re-plans the route at a waypoint when the leg took {text} (the paper's rule T_path > T_eps, "
            f"with a tolerance), or when the rest of the route no longer fits the battery (the risk guard: P_home "
            f"below 1 - risk; the reserve guard: short of its reserve)")
    if rec is None or rec.get("energy") is not None:
        text += ("; on a battery in Wh the rule is on energy: E_path > E_eps x (1 + mission.overrun_tolerance) + "
                 "the energy of mission.overrun_tolerance_s at the cruise speed's power")
    if rec is not None and rec.get("legs"):
        why = [leg.get("replan_reason") for leg in rec["legs"] if leg.get("replan")]
        if why and all(w for w in why):
            over, rest = why.count("overrun"), why.count("rest does not fit")
            text += (f"; this mission: {over} re-plan{'s' if over != 1 else ''} after an overrun, {rest} because "
                     f"the rest no longer fitted")
    return text + "."


def _energy_plan(plan: dict) -> str:
    """The route-plan row's energy columns (E_M, E_Total), or "" on a time budget."""
    if plan.get("e_total_wh") is None:
        return ""
    return f" {_num(plan.get('e_m_wh'), '.1f', 8)} {_num(plan.get('e_total_wh'), '.1f', 8)}"


def _energy_leg(leg: dict) -> str:
    """The leg row's energy columns (E_path, E_eps, E_over, E_left, v), or "" on a time budget."""
    if leg.get("energy_left_wh") is None:
        return ""
    e, e_eps = leg.get("e_path_wh"), leg.get("e_eps_wh")
    over = 100.0 * (e - e_eps) / e_eps if e is not None and e_eps else None
    return (f" {_num(e, '.1f', 7)} {_num(e_eps, '.1f', 7)} {_num(over, '+.1f', 6)} "
            f"{_num(leg.get('energy_left_wh'), '.1f', 7)} {_num(leg.get('mean_speed_m_s'), '.2f', 5)}")


def _fmt_seq(seq) -> str:
    return "{ " + "-".join(str(s) for s in seq) + " }"


def _num(v, fmt: str, width: int) -> str:
    """``v`` formatted right-aligned in ``width`` (``fmt`` like ".1f" or "+.1f"); "-" for None."""
    if v is None:
        return f"{'-':>{width}}"
    sign = "+" if fmt.startswith("+") else ""
    return format(v, f"{sign}{width}{fmt.lstrip('+')}")


def search_outcome(plan: dict) -> str:
    """How a route plan's search ended, in words: what stopped it and whether
    optimality is proven (with the gap); the raw status when the record has
    neither ``stopped_by`` nor ``optimal``."""
    stopped, optimal, gap = plan.get("stopped_by"), plan.get("optimal", "absent"), plan.get("gap")
    if stopped is None and optimal == "absent":
        return f"status {plan.get('status', '?')}"
    parts = [f"stopped by {str(stopped).replace('_', ' ')}" if stopped else "stopped by: not recorded"]
    if optimal is True:
        parts.append("optimal (proven)")
    elif optimal is False:
        parts.append("not proven optimal" + (f", gap {100 * gap:.2f}%" if gap is not None else ""))
    else:
        parts.append("optimality unknown" + (f", gap {100 * gap:.2f}%" if gap is not None else ""))
    return "; ".join(parts)


def _finite(v):
    return v if v is not None and v == v and abs(v) != float("inf") else None


def _p_home(p) -> str:
    """P_home floored to 4 decimals (0.99996 is shown 0.9999, never 1.0000), "-" when not stated."""
    if p is None:
        return f"{'-':>6}"
    return f"{math.floor(float(p) * 1e4) / 1e4:>6.4f}"


def _chance_note(plan: dict) -> str:
    """How the chance constraint searched, after a plan's label ("" without it)."""
    eq = plan.get("equivalent")
    if not eq:
        return ""
    n = plan.get("search_rounds") or 0
    return f"; chance constraint: {eq} ({n} search{'es' if n != 1 else ''})"


def _flag(leg: dict, last: bool, arrived: bool) -> str:
    if last and arrived:
        return "done"
    outcome = leg.get("outcome", "arrived")
    if outcome == "battery_out":
        return "empty"
    if outcome == "diverted":
        return "turn"
    if leg.get("abort"):
        return "home"
    if leg.get("rejoin"):
        return "rejoin"
    return str(int(bool(leg.get("replan"))))


def _survey_mark(leg: dict) -> str:
    """What a survey leg flew, after its row: ``  survey AREA #k (reversed): p % of its lines``."""
    sv = leg.get("survey")
    if not sv:
        return ""
    rev = " reversed" if sv.get("reversed") else ""
    return f"  survey {sv.get('area', '?')} #{sv.get('pattern', '?')}{rev}: {100 * sv.get('flown_share', 0.0):.0f} %"


def survey_summary(rec: dict) -> str:
    """Which survey areas were surveyed: per area the patterns flown (their
    share of the survey lines) and the weight collected of its weight; "" without areas."""
    areas = rec.get("survey_areas") or []
    if not areas:
        return ""
    parts = []
    for a in areas:
        pats = a.get("patterns") or []
        flown = [p for p in pats if p.get("flown_share", 0.0) > 0]
        if not flown:
            parts.append(f"{a.get('name', '?')} not surveyed")
            continue
        parts.append(f"{a.get('name', '?')} {len(flown)}/{len(pats)} patterns, weight "
                     f"{a.get('weight_collected', 0.0):.1f} of {a.get('weight', 0.0):g}")
    return f"survey areas: {'; '.join(parts)} (weight {rec.get('survey_weight', 0.0):.1f} from areas)"


def table2(rec: dict) -> str:
    """The record as the paper's Table 2 (text): per route plan a header row
    and its legs (columns: :data:`TABLE2_COLUMNS`, :func:`table2_legend`)."""
    out = []
    legs = rec.get("legs") or []
    energy = rec.get("energy") is not None
    plan_e = f" {'E_M':>8} {'E_Total':>8}" if energy else ""
    leg_e = f" {'E_path':>7} {'E_eps':>7} {'E_over':>6} {'E_left':>7} {'v':>5}" if energy else ""
    for p_idx, plan in enumerate(rec.get("route_plans") or []):
        seq = plan.get("sequence") or []
        out.append(f"M_SEQ-{p_idx + 1}: {_fmt_seq(seq) if seq else '(none)'}")
        out.append(f"  {'N_Tsk':>5} {'W_M':>6} {'Valid':>5} {'MC':>7} {'T_CPU':>7} {'T_M':>8} {'T_Total':>8}{plan_e}"
                   f" {'P_home':>6} {'T_q':>7} {'K':>4}  {plan.get('planner', '?')}: {search_outcome(plan)}; "
                   f"edge times: {plan.get('estimator', '?')}{_chance_note(plan)}")
        mc = plan.get("mission_cost")
        mc = mc if mc is not None and mc == mc and mc != float("inf") else None
        out.append(f"  {plan.get('n_tasks', 0):>5d} {plan.get('weight', 0.0):>6.0f} {int(bool(plan.get('valid'))):>5d} "
                   f"{_num(mc, '.3f', 7)} {plan.get('cpu_s', 0.0):>7.2f} {plan.get('t_m_s', 0.0):>8.0f} "
                   f"{_num(plan.get('t_total_s', 0.0), '.0f', 8)}{_energy_plan(plan)} {_p_home(plan.get('p_home'))} "
                   f"{_num(_finite(plan.get('quantile_s')), '.0f', 7)} {_num(plan.get('members'), 'd', 4)}")
        mine = [leg for leg in legs if leg.get("plan") == p_idx]
        if mine:
            out.append(f"  {'PP':>3} {'E_G':>7} {'viol':>8} {'path C':>8} {'T_CPU':>6} {'T_path':>8} {'T_eps':>8} "
                       f"{'over':>6} {'T_left':>8} {'FM_re':>5}{leg_e}")
        for k, leg in enumerate(mine):
            edge = f"{leg['edge'][0]}-{leg['edge'][1]}"
            t_eps = leg.get("t_eps_s")
            over = 100.0 * (leg["t_path_s"] - t_eps) / t_eps if t_eps else None
            flag = _flag(leg, leg is legs[-1], bool(rec.get("arrived")))
            out.append(f"  {k + 1:>3} {edge:>7} {leg.get('violation', 0.0):>8.4f} "
                       f"{_num(leg.get('path_cost'), '.1f', 8)} "
                       f"{leg.get('cpu_s', 0.0):>6.2f} {leg['t_path_s']:>8.1f} {_num(t_eps, '.1f', 8)} "
                       f"{_num(over, '+.1f', 6)} {_num(leg.get('remaining_s', 0.0), '.1f', 8)} {flag:>5}"
                       f"{_energy_leg(leg)}{_survey_mark(leg)}")
        out.append("")
    out.append(summary_line(rec))
    return "\n".join(out)


def table2_legend(rec: dict | None = None, width: int = 110) -> str:
    """Every column of :func:`table2` with its unit, and the labels, wrapped
    to ``width`` characters; with a record, also its route cut."""
    time_only = rec is not None and rec.get("energy") is None  # a time budget prints no energy columns
    columns = tuple(c for c in TABLE2_COLUMNS if not (time_only and c in ENERGY_COLUMNS))
    w = max(len(c) for c, _, _ in columns)
    lines = ["Table 2 columns (route-plan rows, then the plan's legs):"]
    for col, unit, text in columns:
        head = f"  {col:<{w}}  {('[' + unit + ']') if unit else '':<8} "
        lines += textwrap.wrap(text, width=width, initial_indent=head, subsequent_indent=" " * len(head))
    notes = [
        "Re-plan rule: " + replan_rule(rec),
        "Route-plan labels: '<planner>: stopped by converged | work budget | wall clock; optimal (proven) | not "
        "proven optimal, gap g% | optimality unknown' (gap = (bound - weight) / bound, for planners that prove a "
        "bound); 'edge times' names the estimator of T_eps (water-forecast: around land in the forecast current; "
        "straight-still: straight lines in still water); 'chance constraint' the deterministic equivalent the "
        "route planner searched (each edge's time its members' mean plus a share of z = the normal's 1 - risk "
        "quantile times its spread) and the searches run before the route passed the exact check of P_home. "
        "A '-' is a value the record does not hold.",
    ]
    if rec is None or rec.get("survey_areas"):
        notes.append("A leg marked 'survey AREA #k: p %' flew that survey pattern of the area (entry to exit, or "
                     "'reversed') and went along p % of its survey lines; it collects that share of the pattern's "
                     "weight.")
    if rec is not None:
        cut, why = (bool(rec.get("route_cut")), rec.get("route_cut_reason")) if "route_cut" in rec else (
            bool(rec.get("aborted_reason")), rec.get("aborted_reason"))
        if cut:
            notes.append(f"Route cut: {why}")
    for n in notes:
        lines += textwrap.wrap(n, width=width, subsequent_indent="  ")
    return "\n".join(lines)


def table2_markdown() -> str:
    """docs/table2.md: what ``synchron run`` prints, every Table 2 column with
    its unit and definition (:data:`TABLE2_COLUMNS`), the labels and the
    re-plan rule (``python -m mission.report docs/table2.md`` writes it)."""
    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    lines = ["# Table 2: what `synchron run` prints", "",
             "<!-- generated by `python -m mission.report docs/table2.md`; do not edit -->", "",
             "`synchron run` prints the mission as the paper's Table 2: one block per route plan (TOM-P), its row "
             "of route columns, then one row per leg (LOP-P) flown on that plan; then the mission's summary line "
             "and, unless `--quiet`, this legend. The same numbers are in `record.json` (`route_plans[]`, "
             "`legs[]`).", "",
             "| column | unit | meaning |", "|---|---|---|"]
    lines += [f"| `{col}` | {unit + ' ' if unit else ''}| {cell(text)} |" for col, unit, text in TABLE2_COLUMNS]
    lines += ["", "## The re-plan rule", "", replan_rule(None) + " The tolerances' defaults are in "
              "docs/scenario.md (`[mission]`); the legend under the table prints the mission's own values and "
              "how many re-plans each cause made. Each leg that ends in a re-plan has `replan_reason` in the "
              "record: `overrun` or `rest does not fit`.", "",
              "## The summary line", "",
              "It says whether the vehicle arrived and with how much time left, and how the weight is made "
              "(W_M's rule): each task edge flown the first time adds its weight, every other edge flown the first "
              "time adds 1, e.g. `weight 68 = 50 from 6 tasks + 18 from 18 transit legs (1 each, W_M's rule)`. "
              "With survey areas, a survey leg adds its pattern's weight times the share of the pattern's lines "
              "it flew, and a hop between two pattern ends of one area adds 0: `weight 23.4 = 10 from 1 task + "
              "8.4 from survey areas (2 patterns of 1 area) + 5 from 5 transit legs (1 each, W_M's rule; 3 hops "
              "between one area's pattern ends count 0)`.",
              ""]
    return "\n".join(lines)


def _clearance_note(rec: dict) -> str:
    parts = []
    if rec.get("min_land_clearance_m") is not None:
        parts.append(f"{rec['min_land_clearance_m']:.1f} m to land")
    if rec.get("min_obstacle_clearance_m") is not None:
        parts.append(f"{rec['min_obstacle_clearance_m']:.1f} m to an obstacle")
    return f" (closest: {', '.join(parts)})" if parts else ""


def _guard_note(rec: dict) -> str:
    """The guard's CPU time and what it kept, after the summary's CPU ("" in records without a guard)."""
    g = rec.get("guard") or {}
    if not g:
        return ""
    keeps = f"P_home >= {1 - g.get('risk', 0.0):g}" if g.get("kind") == "risk" else "a learned reserve"
    return f", guard {rec.get('cpu_guard_s', 0.0):.1f} s ({keeps}, K = {g.get('members', '?')})"


def _weight(v: float) -> str:
    """A weight as the table prints it: whole numbers without decimals, shares of a survey pattern with one."""
    return f"{v:.0f}" if abs(v - round(v)) < 0.05 else f"{v:.1f}"


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'s' if n != 1 else ''}"


def _survey_part(rec: dict) -> str:
    """"8.4 from survey areas (2 patterns of 1 area)" for a record with survey weight, else ""."""
    weight = float(rec.get("survey_weight") or 0.0)
    areas = [a for a in rec.get("survey_areas") or [] if any(p.get("flown_share", 0.0) > 0 for p in a["patterns"])]
    if not areas:
        return ""
    n = sum(1 for a in areas for p in a["patterns"] if p.get("flown_share", 0.0) > 0)
    return f"{_weight(weight)} from survey areas ({_plural(n, 'pattern')} of {_plural(len(areas), 'area')})"


def weight_made(rec: dict) -> str:
    """How the weight collected is made (W_M's rule): "weight 68 = 50 from 6
    tasks + 18 from 18 transit legs (1 each, W_M's rule)", with the survey
    areas' share and the hops between one area's pattern ends (weight 0);
    the total and the tasks alone for a record without the parts."""
    total, n_done = float(rec.get("weight_collected", 0.0)), int(rec.get("n_tasks_done", 0))
    if "weight_from_tasks" not in rec:
        return f"weight {_weight(total)} from {n_done} tasks"
    tasks = float(rec["weight_from_tasks"])
    n_tasks, n_transit = int(rec.get("n_task_legs", n_done)), int(rec.get("n_transit_legs", 0))
    transit = float(rec.get("weight_from_transits", total - tasks - float(rec.get("survey_weight") or 0.0)))
    parts = [f"{_weight(tasks)} from {_plural(n_tasks, 'task')}", _survey_part(rec),
             f"{_weight(transit)} from {_plural(n_transit, 'transit leg')}"]
    rule = ("1 each, " if abs(transit - n_transit) < 1e-9 else "") + "W_M's rule"
    free = int(rec.get("n_free_legs", 0))
    if free:
        rule += f"; {_plural(free, 'hop')} between one area's pattern ends count 0"
    return f"weight {_weight(total)} = " + " + ".join(p for p in parts if p) + f" ({rule})"


def summary_line(rec: dict) -> str:
    """The mission's outcome: arrived or not, time left, weight, tasks,
    distance, plans, safety in the truth, sonar re-plans and fallbacks, CPU;
    then a line for a route cut and one for a failure, with their reasons."""
    arrived = rec.get("arrived")
    state = "arrived" if arrived else "did not arrive"
    energy = rec.get("energy")
    left = (f"{rec.get('remaining_time_s', 0.0):.1f} s left" if energy is None else
            f"{energy.get('remaining_wh', 0.0):.1f} Wh left of {energy.get('budget_wh', 0.0):.1f} Wh after "
            f"{energy.get('mission_time_s', 0.0):.0f} s")
    depart = rec.get("departure")
    if depart is not None:
        left += f" (departed at {depart.get('depart_s', 0.0):.0f} s)"
    s = (f"{state} with {left}; {weight_made(rec)} "
         f"over {rec.get('distance_m', 0.0) / 1000:.1f} km; "
         f"{len(rec.get('route_plans') or [])} route plans, {len(rec.get('legs') or [])} legs; "
         f"{rec.get('collisions', 0)} collisions in the truth{_clearance_note(rec)}; "
         f"{rec.get('event_replans', 0)} sonar re-plans, {rec.get('fallbacks', 0)} fallbacks; "
         f"CPU TOM-P {rec.get('cpu_route_s', 0.0):.1f} s, LOP-P {rec.get('cpu_path_s', 0.0):.1f} s"
         f"{_guard_note(rec)}")
    if rec.get("survey_areas"):
        s += "\n" + survey_summary(rec)
    for r in rec.get("rejoins") or []:
        if r.get("to") is not None:
            s += (f"\nDIVERTED at {r['t_s']:.0f} s on leg {r['leg'][0]}-{r['leg'][1]}: on to waypoint {r['to']}, "
                  f"where TOM-P plans the route again (from there it planned weight {r['planned_weight']:g})")
    if rec.get("route_cut"):
        s += f"\nROUTE CUT: {rec.get('route_cut_reason') or 'no reason recorded'}"
    if rec.get("aborted_reason"):  # a record of an earlier version
        s += f"\nABORTED: {rec['aborted_reason']}"
    if rec.get("failure") or (rec.get("collisions") and "failure" not in rec):
        s += f"\nFAILED: {rec.get('failure') or 'the flown track entered land or an obstacle'}"
    return s


if __name__ == "__main__":  # python -m mission.report docs/table2.md
    import sys
    from pathlib import Path

    if len(sys.argv) != 2:
        print("usage: python -m mission.report PATH (writes docs/table2.md)", file=sys.stderr)
        raise SystemExit(2)
    Path(sys.argv[1]).write_text(table2_markdown(), encoding="utf-8")
