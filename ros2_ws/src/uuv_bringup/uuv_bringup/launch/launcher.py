"""
The fleet launcher behind ``run_fleet.py``: its options, and a run of the whole graph here.

Options become a mission (:func:`resolve`) and a launch plan (launch.plan); the supervisor
(launch.supervisor) runs it; launch.summary says how it went. ``--role controllers`` joins a
run of another host (launch.remote). Exit statuses and what a full disk or another run's
publisher make it say: docs/faults.md.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import datetime as _dt
import os
from pathlib import Path
import shutil
import sys
import tempfile
import traceback
from typing import Callable

from uuv_bringup.cli import port_number as _port_number
from uuv_bringup.cli import positive_float as _positive_float
from uuv_bringup.cli import positive_int as _positive_int
from uuv_bringup.cli import UsageError
from uuv_bringup.cli import vehicle_list as _vehicle_list
from uuv_bringup.launch import plan as launch_plan
from uuv_bringup.launch import remote
from uuv_bringup.launch import runinfo
from uuv_bringup.launch.plan import (DEFAULT_ACK_TIMEOUT_S, DEFAULT_READY_TIMEOUT_S,
                                     DEFAULT_RECORDER_TIMEOUT_S)
from uuv_bringup.launch.plan import FleetOptions, LaunchPlan, LaunchSettings, ViewOptions
from uuv_bringup.launch.rosenv import (
    claim_domain, DomainBusy, MAX_DOMAIN_ID, ros_environment, user_domain
)
from uuv_bringup.launch.runfolder import check_out, full_disk_exit, write_plan
from uuv_bringup.launch.summary import summarise, write_failures
from uuv_bringup.launch.supervisor import Supervisor
from uuv_bringup.paths import DEFAULT_SCENARIO, LAYOUT, ListScenarios, REPO, scenario_argument
from uuv_bringup.viewer import viewer_core
from uuv_ft_controller.gains import ControllerGains, GainsError
from uuv_ft_controller.scenario import load_scenario, Scenario, ScenarioError
from uuv_msgs_py.mission import MissionError, parse_mission_text, RUN_ID
from uuv_msgs_py.schema import shown
from uuv_node_runtime import dds_profile
from uuv_node_runtime.runguard import RUN_ID_ENV
from uuv_node_runtime.status import ExitCode, is_disk_full, write_failure

__all__ = ['main', 'parse_args', 'resolve', 'run', 'settings_of', 'options_of', 'check_out',
           'UsageError', 'REPO', 'DEFAULT_SCENARIO', 'MAX_DOMAIN_ID', 'DEFAULT_ACK_TIMEOUT_S',
           'DEFAULT_READY_TIMEOUT_S', 'PlanEdit']

PlanEdit = Callable[[LaunchPlan], LaunchPlan]
"""A change to a plan before it runs (a test starts a wrapper instead of a node with one)."""

ROLES = ('all', 'plant', 'controllers')


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, status 2, no usage dump
        raise UsageError(message)


def _add_process_options(p: argparse.ArgumentParser) -> None:
    """Add ``--compose`` and ``--separate`` (dest ``compose``: True, False, None by team size)."""
    who = p.add_mutually_exclusive_group()
    who.add_argument(
        '--compose',
        action='store_const',
        const=True,
        dest='compose',
        help='run the N controller nodes in one process with one executor (the default from '
        f'{launch_plan.COMPOSE_FROM_VEHICLES} vehicles on: about half the CPU per sample)',
    )
    who.add_argument(
        '--separate',
        action='store_const',
        const=False,
        dest='compose',
        help='one process per controller node, whatever the team size (the default below '
        f'{launch_plan.COMPOSE_FROM_VEHICLES} vehicles: a controller that dies or stalls takes '
        'only its vehicle)',
    )


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = _Parser(prog='run_fleet.py', description='Run the UUV fleet graph and record a bag.')
    p.add_argument(
        '--vehicles',
        type=_positive_int,
        help="number of vehicles N >= 1 (default: the scenario's, 3)",
    )
    p.add_argument(
        '--duration', type=_positive_float, help='simulated seconds > 0 (default: the whole path)'
    )
    p.add_argument('--scenario', type=scenario_argument, metavar='FILE|NAME',
                   help=f'scenario YAML, or the name of an installed one (default '
                   f'{DEFAULT_SCENARIO.stem}; --list-scenarios lists them)')
    p.add_argument('--list-scenarios', action=ListScenarios)
    p.add_argument(
        '--out',
        type=Path,
        help='bag folder, must not exist (default runs/<date>-<time>_<scenario>)',
    )
    p.add_argument('--overwrite', action='store_true', help='replace an existing bag folder')
    p.add_argument(
        '--real-time', action='store_true', help='pace by the wall clock instead of lockstep'
    )
    p.add_argument(
        '--rate-factor',
        type=_positive_float,
        default=1.0,
        help='with --real-time: simulated seconds per wall second (default 1)',
    )
    p.add_argument(
        '--measure-response',
        action='store_true',
        help='with --real-time: controllers acknowledge every sample so that the plant times '
        'their response (lockstep always does; adds one message per vehicle and sample)',
    )
    p.add_argument(
        '--gain',
        action='append',
        default=[],
        metavar='KEY=VALUE',
        help='override one controller gain, e.g. --gain L=5 or --gain trigger=time (repeatable)',
    )
    _add_process_options(p)
    p.add_argument(
        '--ack-timeout',
        type=_positive_float,
        default=DEFAULT_ACK_TIMEOUT_S,
        help='wall seconds without an acknowledgement (lockstep) or a heartbeat (real time) '
        'before the plant declares a controller dead and gives its vehicle zero thrust '
        f'(default {DEFAULT_ACK_TIMEOUT_S:g})',
    )
    p.add_argument('--no-record', action='store_true', help='do not start the recorder')
    p.add_argument(
        '--recorder-timeout',
        type=_positive_float,
        default=DEFAULT_RECORDER_TIMEOUT_S,
        metavar='S',
        help='wall seconds of silence after which the recorder is declared dead: the run ends '
        f'with exit 3 (default {DEFAULT_RECORDER_TIMEOUT_S:g}; lockstep waits for it until then)',
    )
    p.add_argument('--max-bag-size', type=_positive_float, metavar='MB',
                   help='split the bag into files of this many MB of serialized messages '
                   '(before compression), as rosbag2 does')
    p.add_argument('--max-bag-duration', type=_positive_float, metavar='S',
                   help='split the bag into files of this many simulated seconds')
    p.add_argument('--quiet', action='store_true', help='no progress lines')
    # The live view (viewer.viewer_node): a Foxglove WebSocket server for Foxglove/Lichtblick.
    p.add_argument('--view', nargs='?', const=viewer_core.DEFAULT_PORT, metavar='PORT',
                   type=_port_number, help='serve the fleet live to Foxglove or '
                   f'Lichtblick on PORT (default {viewer_core.DEFAULT_PORT}; 0: any free port)')
    p.add_argument('--view-host', metavar='HOST', help='with --view: the address to listen on '
                   f'(default {viewer_core.DEFAULT_HOST}, this machine only)')
    p.add_argument('--view-rate', type=_positive_float, metavar='HZ', help='with --view: at '
                   'most HZ messages per wall second per topic (default '
                   f'{viewer_core.DEFAULT_RATE_HZ:g})')
    # The fleet across hosts (docs/multi-host.md): the plant's host and the controllers' hosts.
    p.add_argument('--role', choices=ROLES, default='all',
                   help='all: the whole graph here (default); plant: the plant, reference, '
                   'recorder and channel, the controllers on other hosts; controllers: this '
                   "host's controllers, joining a run started with --role plant")
    p.add_argument('--only', type=_vehicle_list, metavar='I,J',
                   help='with --role controllers: only these vehicles (default every one)')
    p.add_argument('--join', metavar='RUN_ID', help='with --role controllers: the run to join '
                   '(default the only one on the domain)')
    p.add_argument('--join-timeout', type=_positive_float, metavar='S',
                   help="with --role controllers: wall seconds to wait for the run's "
                   f'/mission/config (default {remote.DEFAULT_JOIN_TIMEOUT_S:g})')
    p.add_argument('--ready-timeout', type=_positive_float, metavar='S',
                   help='wall seconds the plant waits for every controller to be ready before '
                   f'giving up with status 4 (default {DEFAULT_READY_TIMEOUT_S:g})')
    ns = p.parse_args(argv)
    _check_role(ns, p)
    if ns.view is None and (ns.view_host is not None or ns.view_rate is not None):
        raise UsageError('--view-host/--view-rate need --view')
    if ns.view is not None:
        try:
            viewer_core.check_bind(ns.view_host or viewer_core.DEFAULT_HOST, ns.view)
        except ValueError as err:
            raise UsageError(str(err)) from None
    if ns.no_record and (ns.max_bag_size or ns.max_bag_duration):
        raise UsageError('--max-bag-size/--max-bag-duration need a recorder; allowed without '
                         '--no-record')
    if ns.rate_factor != 1.0 and not ns.real_time:
        raise UsageError('--rate-factor needs --real-time')
    if ns.measure_response and not ns.real_time:
        raise UsageError('--measure-response needs --real-time (lockstep always measures)')
    nice = os.environ.get(launch_plan.NICE_ENV)
    if nice not in (None, '', 'off'):
        raise UsageError(f'{launch_plan.NICE_ENV} = {nice[:40]!r}: allowed off (or unset: the '
                         'plant and the controllers raised in real time)')
    return ns


ROLE_CONTROLLERS_ALLOWS = ('--role', '--only', '--join', '--join-timeout', '--compose',
                           '--separate', '--out', '--overwrite', '--quiet')
"""The options of ``--role controllers``: the mission and its launch settings come from the
plant host (/mission/config), so every other option belongs there."""


def _check_role(ns: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """Refuse options that do not go with the role (one line naming them)."""
    if ns.role != 'controllers':
        given = [o for o, v in (('--only', ns.only), ('--join', ns.join),
                                ('--join-timeout', ns.join_timeout)) if v is not None]
        if given:
            raise UsageError(f'{"/".join(given)} need{"s" * (len(given) == 1)} --role controllers')
        return
    extra = [a.option_strings[0] for a in parser._actions
             if a.option_strings and a.option_strings[0] not in ROLE_CONTROLLERS_ALLOWS
             and a.dest != 'help' and getattr(ns, a.dest) != a.default]
    if extra:
        raise UsageError(f'{", ".join(extra)}: not with --role controllers, which takes the '
                         'mission and its settings from the plant host (/mission/config); '
                         f'allowed {", ".join(ROLE_CONTROLLERS_ALLOWS[1:])}')
    if ns.join is not None and not RUN_ID.fullmatch(ns.join):
        raise UsageError(f'--join {shown(ns.join)}: allowed a run identifier as run_fleet.py '
                         'printed it (e.g. 20261215-101500-3fa2c1d4e5f6)')


def _parse_gain(text: str):
    """KEY=VALUE, the value read as a scenario's values are (YAML 1.2 numbers, bounded)."""
    if '=' not in text:
        raise UsageError(f'--gain {shown(text)}: allowed KEY=VALUE')
    key, value = text.split('=', 1)
    try:
        return key.strip(), parse_mission_text(value, f'--gain {shown(text)}')
    except MissionError as err:
        raise UsageError(str(err)) from None


def resolve(ns: argparse.Namespace) -> tuple[Scenario, Path]:
    """Scenario and run folder from the options (raises UsageError / ScenarioError)."""
    if ns.scenario is not None:
        sc = load_scenario(ns.scenario)
    elif DEFAULT_SCENARIO.is_file():
        sc = load_scenario(DEFAULT_SCENARIO)
    else:
        sc = Scenario()
    if ns.vehicles is not None:
        sc = sc.with_vehicles(ns.vehicles)
    if ns.duration is not None:
        sc = replace(sc, duration_s=ns.duration)
    if ns.gain:
        g = sc.gains.to_dict()
        for item in ns.gain:
            k, v = _parse_gain(item)
            g[k] = v
        try:
            sc = replace(sc, gains=ControllerGains.from_mapping(g))
        except GainsError as err:
            raise ScenarioError(str(err)) from err
    if ns.out is None:
        stamp = _dt.datetime.now().strftime('%Y%m%d-%H%M%S')
        out = Path('runs') / f'{stamp}_{sc.name}'
    else:
        out = ns.out
    check_out(out, ns.overwrite)
    return sc, out


def _how_composed(n: int, ns: argparse.Namespace) -> str:
    if ns.role == 'plant':
        return 'on other hosts'
    how = 'composed' if launch_plan.composed(n, ns.compose) else 'one process each'
    return how + (f' (by team size: composed from {launch_plan.COMPOSE_FROM_VEHICLES})'
                  if ns.compose is None else '')


def settings_of(ns: argparse.Namespace) -> LaunchSettings:
    """Return the launch facts the options give (``run.launch``: the one carrier of them)."""
    return LaunchSettings(lockstep=not ns.real_time, record=not ns.no_record,
                          acknowledge_samples=ns.measure_response, ack_timeout_s=ns.ack_timeout,
                          ready_timeout_s=ns.ready_timeout or DEFAULT_READY_TIMEOUT_S)


def options_of(ns: argparse.Namespace, work: Path, out: Path, env: dict) -> FleetOptions:
    """Return the plan options (launch.plan.FleetOptions) the command line gives."""
    view = None if ns.view is None else ViewOptions(
        ns.view, ns.view_host or viewer_core.DEFAULT_HOST,
        float(ns.view_rate or viewer_core.DEFAULT_RATE_HZ))
    return FleetOptions(work, out, env, controllers_here=ns.role != 'plant', compose=ns.compose,
                        rate_factor=ns.rate_factor, max_bag_size_mb=ns.max_bag_size or 0.0,
                        max_bag_duration_s=ns.max_bag_duration or 0.0, view=view,
                        recorder_timeout_s=ns.recorder_timeout)


def _progress(quiet: bool) -> Callable[[dict], None]:
    """Return the handler of the plant's status lines (progress, ready)."""
    def on_plant_status(status: dict) -> None:
        if quiet:
            return
        if status['event'] == 'progress':
            t, total = status['t_s'], status['total_s']
            print(f'run_fleet: progress t={t:.2f} of {total:.2f} s '
                  f'({100.0 * t / max(total, 1e-9):.0f}%), '
                  f'real-time factor {status["real_time_factor"]:.1f}', flush=True)
        elif status['event'] == 'ready':
            print('run_fleet: all nodes ready, mission started', flush=True)
    return on_plant_status


def _on_viewer_status(st: dict) -> None:
    if st['event'] == 'viewer':
        print(f'run_fleet: live view at {st["url"]} (Foxglove or Lichtblick: open a Foxglove '
              f'WebSocket connection; layout {LAYOUT})', flush=True)


def run(sc: Scenario, out: Path, ns: argparse.Namespace, domain: int | None = None,
        edit: PlanEdit | None = None) -> int:
    """Run the mission ``sc`` with the graph of ``ns.role`` (all or plant); the exit status."""
    env = ros_environment()
    if domain is not None:  # the domain this run claimed (rosenv.claim_domain)
        env['ROS_DOMAIN_ID'] = str(domain)
    # The run's identity and launch facts: in the scenario the nodes read (/mission/config,
    # the bag) and, as their DDS enclave, in every node (uuv_node_runtime.runguard).
    sc = replace(sc, run=runinfo.run_info(launch=settings_of(ns).to_dict()))
    env[RUN_ID_ENV] = sc.run.id
    # A DDS lease past every stall the run tolerates (uuv_node_runtime.dds_profile).
    lease = dds_profile.lease_for(ns.recorder_timeout, ns.ack_timeout)
    env.setdefault(dds_profile.LEASE_ENV, f'{lease:g}')
    if ns.overwrite and out.exists():
        shutil.rmtree(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    # Logs and reports live in a work folder during the run and move into the bag folder at the end
    # (rosbags' Writer creates the bag folder itself and refuses an existing one).
    work = Path(tempfile.mkdtemp(prefix=f'.{out.name}.', dir=out.parent))
    plan = launch_plan.fleet_plan(sc, options_of(ns, work, out, env))
    if edit is not None:
        plan = edit(plan)
    try:
        write_plan(work, plan)
    except OSError as err:  # a full disk before anything started: nothing is left behind
        shutil.rmtree(work, ignore_errors=True)
        if not is_disk_full(err):
            raise
        print(f'run_fleet: {write_failure(err)}; nothing started; allowed --out on a disk '
              'with free space', file=sys.stderr)
        return ExitCode.DISK_FULL
    settings = LaunchSettings.of(sc)
    say = (lambda *a: None) if ns.quiet else (lambda *a: print(*a, flush=True))
    say(f'run_fleet: scenario {sc.name!r}, {sc.n_vehicles} vehicles, '
        f'{sc.mission_duration_s:.1f} s simulated, '
        f'{"lockstep" if settings.lockstep else f"real time x{ns.rate_factor:g}"}, '
        f'controllers {_how_composed(sc.n_vehicles, ns)}, '
        f'ROS_DOMAIN_ID={env["ROS_DOMAIN_ID"]}, out {out}, run {sc.run.id}')
    with Supervisor(work, out, say) as sup:
        try:
            children = sup.start(plan, {'plant': _progress(ns.quiet),
                                        'viewer': _on_viewer_status})
            if ns.role == 'plant':  # what to run on the controllers' hosts
                print(remote.join_hint(sc, env), flush=True)
            end = sup.watch(children)
            if end.reason == 'signal':
                return end.signal_status
            bag = out if settings.record else None
            if end.foreign is not None:  # another run's publisher: one line, the bag suspect
                line = runinfo.foreign_line(*end.foreign, children, sc.run.id)
                print(f'run_fleet: {line}; {runinfo.bag_verdict(bag, line)}; allowed only this '
                      "run on its fleet's topics: stop the other process, or choose another "
                      'ROS_DOMAIN_ID', file=sys.stderr)
                return ExitCode.FOREIGN_PUBLISHER
            failed = write_failures(children, end.child('recorder'), out)
            return summarise(sc, out, bag, work / 'reports', end.child('plant'), end.plant_code,
                             end.died, ns.quiet, failed, controllers_here=ns.role != 'plant',
                             children=children)
        except OSError as err:  # a log could not even be created: the disk is full
            return full_disk_exit(err)


def main(argv: list[str] | None = None, edit: PlanEdit | None = None) -> int:
    """
    Run run_fleet.py: exit 0, 2 (bad input, one line), or another ExitCode; no traceback.

    An internal error (a defect, not bad input) is one line and exit 1; ``UUV_DEBUG=1`` shows
    its traceback. ``edit`` changes the launch plan before it runs.
    """
    try:
        return _main(sys.argv[1:] if argv is None else argv, edit)
    except Exception as err:  # noqa: B902 - the last line of defence of the CLI contract
        if os.environ.get('UUV_DEBUG'):
            raise
        where = traceback.extract_tb(err.__traceback__)[-1]
        print(f'run_fleet: internal error: {type(err).__name__}: {shown(str(err))} '
              f'({Path(where.filename).name}:{where.lineno}; UUV_DEBUG=1 shows the traceback)',
              file=sys.stderr)
        return ExitCode.FAILURE


def _main(argv: list[str], edit: PlanEdit | None = None) -> int:
    try:
        ns = parse_args(argv)
        if ns.role == 'controllers':  # joins a run: no scenario here, no domain claimed
            return remote.run_controllers(ns, edit)
        sc, out = resolve(ns)
    except (UsageError, ScenarioError) as err:
        print(f'run_fleet: {err}', file=sys.stderr)
        return ExitCode.BAD_INPUT
    # The run claims its domain before anything starts (rosenv.claim_domain): a second run on
    # the same domain refuses at once instead of mixing with this one.
    try:
        chosen = user_domain()
    except UsageError as err:
        print(f'run_fleet: {err} (or unset: a free one is picked)', file=sys.stderr)
        return ExitCode.BAD_INPUT
    try:
        claim = claim_domain(f'run_fleet --out {out}', chosen)
    except DomainBusy as err:
        print(f'run_fleet: {err}', file=sys.stderr)
        return ExitCode.BAD_INPUT if chosen is not None else ExitCode.FAILURE
    try:
        return run(sc, out, ns, claim.domain, edit)
    finally:
        claim.release()


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
