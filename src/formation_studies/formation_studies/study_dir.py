"""A study's output directory: made new, or resumed only by the same study.

``study.json`` in the directory records the study's name, its path and the SHA-256
of the study file and base scenario (:func:`formation_studies.study_spec.study_hash`).
A directory that holds anything is refused without ``resume``; with it, it must
hold a ``study.json`` of the same hash, so the finished runs in its journal are runs
of this very study.
"""

import json
from pathlib import Path

#: The record of which study a directory belongs to.
MARKER = 'study.json'


class StudyDirError(ValueError):
    """An output directory the study may not write into."""


def prepare_study_dir(out, study, resume):
    """Create or check ``out`` for ``study``; returns it as a Path.

    Raises
    ------
    StudyDirError
        If ``out`` is a file; holds anything and ``resume`` is false; or, with
        ``resume``, is not a study directory or belongs to another study file or
        content.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise StudyDirError(f'{out} is not a directory')
    marker = out / MARKER
    if resume:
        if not marker.is_file():
            raise StudyDirError(f'{out}: nothing to resume (no {MARKER})')
        try:
            recorded = json.loads(marker.read_text(encoding='utf-8'))
        except (OSError, json.JSONDecodeError) as err:
            raise StudyDirError(f'{out}/{MARKER}: unreadable ({err})') from None
        if recorded.get('sha256') != study.sha256:
            raise StudyDirError(
                f'{out}: was written by a study whose file or base scenario differs '
                f'(hash {str(recorded.get("sha256"))[:12]}..., now {study.sha256[:12]}...); '
                'resume only an unchanged study, or use a new directory')
        return out
    if out.exists() and any(out.iterdir()):
        raise StudyDirError(f'{out}: not empty; --resume to go on with the study it holds, '
                            'or use a new directory')
    out.mkdir(parents=True, exist_ok=True)
    marker.write_text(json.dumps({'name': study.name, 'study': str(study.path),
                                  'scenario': str(study.scenario_path),
                                  'sha256': study.sha256}, indent=2) + '\n', encoding='utf-8')
    return out
