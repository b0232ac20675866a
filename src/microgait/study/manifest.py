"""``manifest.json``: what the last study run in a folder was (versions, definition, trials).

The runner writes it through :class:`Manifest` and the report reads it back through the
same model, so a manifest of the wrong shape (``{"trials": 5}``, ``"x"``, rows of the
wrong length or type) is a one-line error naming the file, never a traceback deep in the
report. Fields that older microgait versions did not write are optional.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, StrictInt, StrictStr, ValidationError

from microgait.errors import ConfigError

#: File name of the manifest inside a study folder.
MANIFEST_FILE = "manifest.json"
#: Largest manifest read [bytes] (100 000 trials take about 12 MB).
MAX_MANIFEST_BYTES = 64 * 1024 * 1024

#: One trial of the study: (key, robot, condition, course seed).
TrialEntry = tuple[StrictStr, StrictStr, StrictStr, Annotated[StrictInt, Field(ge=0)]]


class _Plain(BaseModel):
    model_config = ConfigDict(extra="allow", frozen=True)


class StudySection(_Plain):
    """The study definition in its plain form (``StudyDefinition.to_dict()``)."""

    study: dict[StrictStr, Any] = {}
    conditions: dict[StrictStr, dict[StrictStr, Any]] = {}


class Manifest(_Plain):
    """The manifest of a study folder."""

    study: StudySection = StudySection()
    versions: dict[StrictStr, StrictStr] = {}
    python: StrictStr | None = None
    robots: list[StrictStr] = []
    conditions: dict[StrictStr, dict[StrictStr, Any]] = {}
    """Full gait parameters of each condition."""
    n_trials: Annotated[StrictInt, Field(ge=0)] | None = None
    trials: list[TrialEntry] | None = None
    """Every trial of the study, in run order."""


def write_manifest_text(manifest: Manifest) -> str:
    """The manifest as JSON text (standard JSON: no NaN)."""
    return json.dumps(manifest.model_dump(mode="json"), indent=1, allow_nan=False) + "\n"


def read_manifest(folder: Path) -> dict[str, Any] | None:
    """The manifest of ``folder`` as a plain dict, validated; None when there is none.

    Raises:
        ConfigError: naming the file: unreadable, not JSON, or of the wrong shape.
    """
    path = Path(folder) / MANIFEST_FILE
    if not path.is_file():
        return None
    try:
        if path.stat().st_size > MAX_MANIFEST_BYTES:
            raise ConfigError(str(path), f"larger than {MAX_MANIFEST_BYTES // 2**20} MiB")
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigError(str(path), f"unreadable manifest: {error}") from None
    except (ValueError, RecursionError) as error:
        raise ConfigError(str(path), f"unreadable manifest: not JSON ({error})") from None
    if not isinstance(data, dict):
        raise ConfigError(str(path), f"a manifest is a JSON object, not {type(data).__name__}")
    try:
        manifest = Manifest.model_validate(data)
    except ValidationError as error:
        first = error.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "manifest"
        raise ConfigError(str(path), f"{where}: {first['msg']}") from None
    if manifest.trials is not None and manifest.n_trials not in (None, len(manifest.trials)):
        raise ConfigError(
            str(path),
            f"n_trials is {manifest.n_trials} but {len(manifest.trials)} trials are listed",
        )
    plain = manifest.model_dump(mode="json")
    return {key: value for key, value in plain.items() if value is not None}
