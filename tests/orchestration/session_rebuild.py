"""The session's smoke-scale `full_rebuild`, run in a subprocess of the test session
(tests/conftest.py: smoke_rebuild) so that the tests that do not read its state run meanwhile.

    python -m tests.orchestration.session_rebuild <instance folder> <run-id file>

It executes the job in process, as the session did in its own process before, into a persistent
Dagster instance in <instance folder>, and writes the run's id to <run-id file> once the run has
ended, successful or not: the session reads the run's events back from the instance. The state
folder is the environment's VEHICLE_ASSETS_HOME, the temporary folder its TMPDIR, and the
definitions are a smoke-scale code location's (VEHICLE_ASSETS_SCALE=smoke).
"""

from __future__ import annotations

import sys
from pathlib import Path


def main(argv: list[str]) -> int:
    """Run the job; 0 once its run ended and its id is written, 2 for wrong arguments."""
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    instance_folder, run_id_file = (Path(a) for a in argv)
    from dagster import DagsterInstance

    from vehicle_assets.definitions import defs

    job = defs.resolve_job_def("full_rebuild")
    instance_folder.mkdir(parents=True, exist_ok=True)
    with DagsterInstance.local_temp(tempdir=str(instance_folder)) as instance:
        result = job.execute_in_process(
            instance=instance,
            run_config={"resources": {"scale": {"config": {"profile_name": "smoke"}}}},
            raise_on_error=False,
        )
    written = run_id_file.with_name(run_id_file.name + ".tmp")
    written.write_text(result.run_id)
    written.replace(run_id_file)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
