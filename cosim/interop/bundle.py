"""Pack a Reference FMU's CSV trajectory into a copy of that FMU, so that an archive stands on its own.

The Reference FMU flies a CSV table with ``trajectory = csv`` and reads a relative ``trajectory_file`` in its
own resources folder only (never in the host's working directory, fmus/reference/README.md). An SSP archive
or a container FMU built from a system whose trajectory file is a file on this machine would name a file the
receiving tool does not have. Here a copy of the FMU gets the file as ``resources/trajectories/<name>`` and
``trajectory_file`` becomes ``trajectories/<name>``: the archive carries the data and every host reads the
same bytes.
"""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

from ..core.errors import SystemDescriptionError
from ..core.system import System, fmu_path

#: Folder inside the FMU's resources that holds the packed trajectories.
FOLDER = "trajectories"
#: The Reference FMU's parameter that names the CSV file.
FILE = "trajectory_file"


def _is_reference(path: Path) -> bool:
    """True for a project Reference FMU (its model identifier is Reference)."""
    try:
        with zipfile.ZipFile(path) as z:
            head = z.read("modelDescription.xml")[:2048].decode("utf-8", "replace")
    except (OSError, KeyError, zipfile.BadZipFile):
        return False
    return 'modelName="Reference"' in head


def pack_trajectories(system: System, fmu_dir: Path | str, work: Path) -> tuple[System, list[str]]:
    """``system`` with each trajectory file packed into a copy of its Reference FMU under ``work``.

    Returns the new system (those components name the copies by absolute path, their ``trajectory_file`` the
    packed file) and one line per packed file. A file that does not exist is a one-line error naming it.
    """
    out, notes = system, []
    for name, entry in system.components.items():
        value = system.parameters.get(name, {}).get(FILE)
        if not (isinstance(value, str) and value):
            continue
        source = fmu_path(entry, fmu_dir)
        if not _is_reference(source):
            continue
        csv = Path(value)
        if not csv.is_absolute() or not csv.is_file():
            if csv.is_absolute() or not _packed(source, value):
                raise SystemDescriptionError(f"{name}.{FILE} = {value!r}: no such CSV file to pack")
            continue  # already a file inside the FMU's resources
        work.mkdir(parents=True, exist_ok=True)
        copy = work / f"{name}__{source.name}"
        shutil.copy2(source, copy)
        arcname = f"resources/{FOLDER}/{csv.name}"
        with zipfile.ZipFile(copy, "a", zipfile.ZIP_DEFLATED) as z:
            if arcname in z.namelist():
                raise SystemDescriptionError(f"{source.name} already holds {arcname}")
            z.write(csv, arcname)
        out = out.with_component(name, str(copy.resolve())).with_parameters({f"{name}.{FILE}": f"{FOLDER}/{csv.name}"})
        notes.append(f"{name}: {csv} packed into {source.name} as {arcname}")
    return out, notes


def _packed(fmu: Path, relative: str) -> bool:
    """True if ``relative`` names a file inside the FMU's resources folder."""
    try:
        with zipfile.ZipFile(fmu) as z:
            return f"resources/{relative}" in z.namelist()
    except (OSError, zipfile.BadZipFile):
        return False
