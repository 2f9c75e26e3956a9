"""``uav-coverage run --ros``: the ROS checks of the run's flags, then the typed options the
runner flies (``runner.ros_options.RosRunOptions``); the runner never sees argparse."""
from __future__ import annotations

import argparse
from pathlib import Path

from ..runner.ros_options import RosRunOptions, TeacherOptions
from .errors import CliError


def ros_options(args: argparse.Namespace, scenario) -> RosRunOptions:
    """The runner's options of checked ``run --ros`` arguments (``scenario``: loaded, its
    overrides applied)."""
    teacher = None
    if args.policy == "llm":
        teacher = TeacherOptions(backend=args.llm_backend or "gemini", model=args.llm_model,
                                 base_url=args.llm_base_url,
                                 cache_dir=Path(args.llm_cache) if args.llm_cache else None)
    return RosRunOptions(
        scenario=scenario, out=Path(args.out), policy=args.policy, quiet=bool(args.quiet),
        intent_deadline_s=getattr(args, "intent_deadline", None),
        step_period_s=getattr(args, "step_period", None),
        chaining=getattr(args, "chaining", None),
        record_values=bool(getattr(args, "record_values", False)),
        student_model=args.student_model, mavlink=args.mavlink,
        mavlink_params=dict(getattr(args, "mavlink_params", None) or {}),
        mavlink_linger_s=float(getattr(args, "mavlink_linger", None) or 0.0),
        wait_for_arrival=bool(args.wait_for_arrival), teacher=teacher,
        coordination=getattr(args, "coordination", None))


def fly_ros(args: argparse.Namespace, scenario) -> int:
    """Check what only a ROS run needs (policy, domain, limits, the teacher's options), then
    fly the mission (across network namespaces with --hosts netns); the exit status."""
    from . import run_checks
    from .arg_types import out_dir as _out_dir
    from .cmd_run import LLM_POLICY, make_llm_teacher
    from .hosts_args import hosts_mission

    if getattr(args, "coordination", None) == "onboard" and args.policy == LLM_POLICY:
        raise CliError("--coordination onboard: the live teacher decides for every UAV from "
                       "the ground, so --policy llm needs --coordination ground")
    if getattr(args, "coordination", None) == "onboard" and getattr(args, "wait_for_arrival",
                                                                    None):
        raise CliError("--coordination onboard does not wait for the vehicles yet: drop "
                       "--wait-for-arrival or use --coordination ground")
    run_checks.check_ros_policy(args.policy)   # an offline teacher: refused here
    run_checks.check_domain_env()
    run_checks.check_ros_limits(scenario, args.policy, bool(args.mavlink))
    if args.policy == LLM_POLICY:
        make_llm_teacher(args)   # the same clear errors (key, model, URL) before any node
    try:
        from ..runner.ros_run import run_ros_mission
    except ModuleNotFoundError as e:
        raise CliError(f"--ros cannot start: missing module {e.name!r} (is the ROS environment "
                       "installed? try `make setup`); run without --ros for a headless "
                       "mission") from None
    _out_dir(args.out)
    opts = ros_options(args, scenario)
    # --hosts netns: the runner flies the mission hosts_mission makes (it imports no hosts/)
    status = run_ros_mission(opts, wrap=lambda m, say: hosts_mission(m, args, say))
    return status if isinstance(status, int) else 0
