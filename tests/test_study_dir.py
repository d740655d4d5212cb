"""A study's directory: new or empty to start, and resumed only by the same study."""

import pytest

from formation_studies.study_dir import MARKER, StudyDirError, prepare_study_dir
from formation_studies.study_spec import load_study
from study_checks import write_study


def test_a_new_directory_records_the_study_and_resumes_only_for_it(tmp_path):
    study = load_study(write_study(tmp_path))
    out = prepare_study_dir(tmp_path / 'out', study, resume=False)
    assert (out / MARKER).is_file()
    assert prepare_study_dir(out, study, resume=True) == out
    changed = load_study(write_study(tmp_path, seeds={'runs_per_cell': 5}))
    with pytest.raises(StudyDirError, match='differs'):
        prepare_study_dir(out, changed, resume=True)


def test_a_directory_that_holds_anything_is_refused_without_resume(tmp_path):
    study = load_study(write_study(tmp_path))
    (tmp_path / 'out').mkdir()
    (tmp_path / 'out' / 'notes.txt').write_text('mine')
    with pytest.raises(StudyDirError, match='not empty'):
        prepare_study_dir(tmp_path / 'out', study, resume=False)
    with pytest.raises(StudyDirError, match='nothing to resume'):
        prepare_study_dir(tmp_path / 'out', study, resume=True)
    (tmp_path / 'file').write_text('')
    with pytest.raises(StudyDirError, match='not a directory'):
        prepare_study_dir(tmp_path / 'file', study, resume=False)
