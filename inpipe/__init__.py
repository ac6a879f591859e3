"""inpipe: co-simulation components of a screw in-pipe inspection robot.

Subpackages elsewhere in the repository: ``inpipe_model`` (fmu_src/, the pure
plant model), ``inpipe_control`` (controller/, the control design) and
``inpipe_fmi`` (fmu_src/, pythonfmu plumbing). This package holds the
orchestration: building FMUs, the fmpy master, scenarios, report and the CLI.
"""
__version__ = "0.1.0"
