"""What a fleet run says at its end (``--role all`` / ``plant``): the table and the exit status."""

from __future__ import annotations

import json
from pathlib import Path
import sys

from uuv_bringup.analysis import holes
from uuv_bringup.launch import ends
from uuv_bringup.launch.children import Child
from uuv_bringup.launch.runfolder import load_json
from uuv_bringup.record import metadata
from uuv_msgs_py import names
from uuv_node_runtime.status import ExitCode, is_disk_full

__all__ = ['write_failures', 'summarise']


def _strip_node_name(line: str) -> str:
    """Return a node's cause line without its leading ``name: `` (the launcher names it)."""
    head, sep, rest = line.partition(': ')
    return rest if sep and head and ' ' not in head else line


def write_failures(children: list[Child], recorder: Child | None, out: Path
                   ) -> tuple[list[str], bool, bool]:
    """
    Return what failed to be written: (lines for stderr, any write failure, a full disk).

    A node that ended with DISK_FULL is named with its cause (its last line); the logs that
    lost lines are named with how many, on one line; the recorder's ``bag_failed`` status
    gives the last line, with the time of the failure, how far the bag is kept and how to
    repair it.
    """
    lines: list[str] = []
    disk = False
    event = recorder.events.get('bag_failed') if recorder is not None else None
    for c in children:
        if c.proc.returncode == ExitCode.DISK_FULL and not (c is recorder and event):
            cause = _strip_node_name(c.last_error()) or 'disk full (status 5)'
            lines.append(f'run_fleet: /{c.name}: {cause}')
            disk = True
    lossy = [c for c in children if c.lost_lines]
    if lossy:
        errors = [c.log_error for c in lossy if c.log_error is not None]
        why = errors[0].strerror if errors else 'write error'
        lines.append(f'run_fleet: logs: {sum(c.lost_lines for c in lossy)} line(s) not written '
                     f'({why}): ' + ', '.join(f'{c.log_path.name} {c.lost_lines}' for c in lossy))
        disk = disk or any(is_disk_full(e) for e in errors)
    if event is not None:
        disk = disk or bool(event.get('disk_full'))
        head = 'disk full' if event.get('disk_full') else f'write error ({event.get("error")})'
        t, kept = event.get('t_s'), event.get('kept_s')
        at = 'before the first message' if t is None else f'at t = {t:.3f} s'
        if event.get('closing'):
            at += ' (closing the bag)'
        if kept is None:
            what = 'nothing of the bag kept (no complete chunk reached the disk)'
        else:
            what = (f'bag kept up to t = {kept:.3f} s ({event.get("kept_messages")} messages); '
                    f'repair it: python scripts/repair_bag.py {out} --out NEW (NEW on a disk '
                    'with free space)')
        lines.append(f'run_fleet: recorder: {head} {at}, {what}')
    return lines, bool(lines), disk


def _abnormal_end(bag, plant, plant_code, dead, died, children) -> tuple[str, int] | None:
    """
    Return (the one line, the exit status) of a run whose node ended abnormally, or None.

    Every node kind the same (launch.ends): how it ended (the signal), the simulated time of
    the last sample in the bag, what became of the bag. A dead recorder (exited, or declared
    dead by the plant after ``--recorder-timeout``) and dead controllers: exit 3; the plant or
    another node: exit 1.
    """
    by_name = {c.name: c for c in children}
    recorder = next((c for c in children if c.role == 'recorder'), None)
    if plant is not None and 'recorder_dead' in plant.events:
        cause = _strip_node_name(plant.last_error())
        return f'run_fleet: {cause}; the bag ends {ends.when_and_bag(bag)}', ExitCode.DEAD_NODE
    if recorder is not None and recorder.name in died:
        return ends.end_line('recorder', recorder.proc.returncode, bag, _cause(recorder),
                             recorder.killed_after_s) + '; the mission was stopped', \
            ExitCode.DEAD_NODE
    if dead or plant_code == ExitCode.DEAD_CONTROLLER:
        declared = ends.declared_dead(plant.log_path if plant is not None else None)
        parts = [ends.controller_line(d, _how_dead(d, by_name, died), declared.get(d), bag)
                 for d in dead or sorted(declared)]
        t = ends.last_sample_s(bag)
        return (f'run_fleet: dead controller(s): {"; ".join(parts)}; zero thrust on their '
                f'vehicles from then on, the mission ran on to t = '
                f'{"?" if t is None else format(t, ".3f")} s; {ends.bag_fate(bag)}',
                ExitCode.DEAD_CONTROLLER)
    if plant_code != ExitCode.OK:
        return ends.end_line('plant', plant_code, bag, _cause(plant)), ExitCode.FAILURE
    if died:  # one line each (the mission ran on without them)
        lines = []
        for name, why in died.items():
            c = by_name.get(name)
            lines.append(f'run_fleet: node ended badly: /{name} ({why})' if c is None else
                         ends.end_line(name, c.proc.returncode, bag, _cause(c),
                                       c.killed_after_s, ran_on=True))
        return '\n'.join(lines), ExitCode.FAILURE
    return None


def _per_stream(lost: dict) -> str:
    """Return ``/uuv_1/odom 128, /uuv_1/accel 128``."""
    return ', '.join(f'{t} {v["lost"]}' for t, v in lost.items())


def _incomplete_bag(bag: Path | None, repdir: Path, rep_plant: dict) -> str:
    """
    Return the line of a bag short of what was published ('' if none lost).

    Every recorded stream's messages in the bag against the counts its publishers report at
    their end (analysis.holes.message_loss); the loss is written to the bag's metadata.yaml
    (``custom_data.lost_messages``, JSON). The recorder's own count of the holes in the
    per-sample streams (``lost_samples``) stands where no publisher's report is here.
    """
    rep_rec = load_json(repdir / 'recorder.json') or {}
    if bag is None or not rep_rec:
        return ''
    reports = [load_json(p) or {} for p in sorted(repdir.glob('*.json'))
               if p.name != 'recorder.json']
    loss = holes.message_loss(bag, holes.published_counts(reports), rep_rec.get('written') or {},
                              float(rep_plant.get('sim_time_s') or 0.0))
    if loss:
        kept = metadata.set_custom_data(bag, 'lost_messages', json.dumps(loss, sort_keys=True))
        where = (f'listed in {bag}/metadata.yaml custom_data.lost_messages' if kept
                 else f'not written to {bag}/metadata.yaml')
        return f'run_fleet: incomplete bag: {holes.loss_line(loss)}; {where}'
    lost = rep_rec.get('lost') or {}
    if not lost:
        return ''
    total = sum(v['lost'] for v in lost.values())
    first = min(h[0] for v in lost.values() for h in v['holes'])
    return (f'run_fleet: incomplete bag: {total} samples missing in {len(lost)} stream(s) '
            f'from t = {first:.3f} s ({_per_stream(lost)}); '
            f'listed in {bag}/metadata.yaml custom_data.lost_samples')


def _how_dead(node: str, by_name: dict, died) -> str:
    """Return how a dead controller's process ended (its own, or the composed one's; '')."""
    name = node.lstrip('/')
    if name in by_name:
        return ends.how_it_ended(by_name[name].proc.returncode) if name in died else ''
    composed = by_name.get('controllers')
    if composed is None or 'controllers' not in died:
        return ''
    return f'{ends.how_it_ended(composed.proc.returncode)} (its process /controllers)'


def _cause(c: Child) -> str:
    """Return a node's own last line, without its name ('' if none)."""
    return _strip_node_name(c.last_error()) if c is not None else ''


def summarise(sc, out, bag, repdir, plant, plant_code, died, quiet, failed,
              controllers_here: bool = True, children: list[Child] = ()) -> int:
    """Print the run's table (unless ``quiet``) and its failures; return the exit status."""
    rep_plant = load_json(repdir / 'plant.json') or {}
    dead = list(rep_plant.get('dead_controllers', []))
    rows = []
    for i in range(1, sc.n_vehicles + 1):
        vn = names.vehicle_name(i)
        r = load_json(repdir / f'{vn}_controller.json')
        if r is None:  # not written (a full disk, a killed node): nothing to show
            rows.append(None)
            continue
        samples = r.get('samples', 0)
        ev = r.get('events', 0)
        rows.append(
            (
                vn,
                ev,
                samples,
                (ev / samples) if samples else float('nan'),
                r.get('final_position_error_m'),
                r.get('min_inter_event_s'),
                r.get('mean_inter_event_s'),
            )
        )
    if not quiet:
        print(
            f'\n{"vehicle":8} {"wrench msgs":>11} {"samples":>8} {"update ratio":>12} '
            f'{"final |e| m":>12} {"min IET s":>10} {"mean IET s":>10}'
        )
        fmt = lambda v, f: '-' if v is None else format(v, f)  # noqa: E731
        for i, row in enumerate(rows, start=1):
            if row is None:
                where = ('(no report)' if controllers_here else '(controller on another host: '
                         'its report is there, its messages in the bag)')
                print(f'{names.vehicle_name(i):8} {where}')
                continue
            vn, ev, s, ratio, fe, mn, mean = row
            print(
                f'{vn:8} {ev:11d} {s:8d} {ratio:12.3f} {fmt(fe, "12.4f")} '
                f'{fmt(mn, "10.3f")} {fmt(mean, "10.3f")}'
            )
        wall, sim = rep_plant.get('mission_wall_s'), rep_plant.get('sim_time_s')
        if wall is not None and sim is not None:
            line = (f'\nplant: {sim:.2f} s simulated in {wall:.2f} s wall '
                    f'(real-time factor {sim / max(wall, 1e-9):.2f})')
            if rep_plant.get('worst_lag_s') is not None:
                line += (
                    f'; real time x{rep_plant.get("rate_factor"):g}, worst lag of the plant '
                    f'clock behind the wall clock {rep_plant["worst_lag_s"] * 1e3:.1f} ms'
                )
            print(line)
            resp = rep_plant.get('controller_response_ms') or {}
            if resp.get('count'):
                print(f'plant: controller response (sample published -> acknowledged) '
                      f'p50 {resp["p50"]:.2f} ms, p99 {resp["p99"]:.2f} ms, '
                      f'max {resp["max"]:.2f} ms; {resp["count"]} of '
                      f'{rep_plant["samples"] * sc.n_vehicles} vehicle-samples acknowledged')
        if rep_plant.get('run_id'):
            print(f'\nrun: {rep_plant["run_id"]}')
        if bag is not None:
            print(f'{"" if rep_plant.get("run_id") else chr(10)}bag: {bag}')
    if plant_code == ExitCode.BAD_INPUT:
        # The launcher validated the scenario before starting anything, so a node refusing it
        # now is an inconsistency between the two checks (a defect), not bad input: exit 1.
        print(f'run_fleet: internal error: the plant refused a scenario the launcher had '
              f'accepted: {plant.last_error()}', file=sys.stderr)
        return ExitCode.FAILURE
    lines, write_failed, disk_full = failed
    if write_failed:  # the bag, a report or a log is incomplete: said before anything else
        for line in lines:
            print(line, file=sys.stderr)
        return ExitCode.DISK_FULL if disk_full else ExitCode.FAILURE
    ended = _abnormal_end(bag, plant, plant_code, dead, died, children)
    if ended is not None:
        line, code = ended
        print(line, file=sys.stderr)
        return code
    line = _incomplete_bag(bag, repdir, rep_plant)
    if line:  # real time: the recorder fell behind its history (docs/faults.md, "Stalls")
        print(line, file=sys.stderr)
        return ExitCode.BAG_INCOMPLETE
    if bag is not None and not (bag / 'metadata.yaml').is_file():
        print(f'run_fleet: the recorder did not close the bag {bag}', file=sys.stderr)
        return ExitCode.FAILURE
    return ExitCode.OK
