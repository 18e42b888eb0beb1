"""`bench data` finds VLN-CE's files only through $WAYPOINT_VLN_SHARED_DATA (never a path outside the repo)."""

from waypoint_vln.bench.data import REFERENCE_DATA_ENV, real_r2r_dir


def test_reference_folder_comes_from_the_environment_variable(tmp_path, monkeypatch):
    monkeypatch.delenv(REFERENCE_DATA_ENV, raising=False)
    assert real_r2r_dir() is None
    monkeypatch.setenv(REFERENCE_DATA_ENV, str(tmp_path))
    assert real_r2r_dir() is None  # the variable names a folder without the R2R-CE files
    (tmp_path / "R2R_VLNCE_v1-3_preprocessed").mkdir()
    assert real_r2r_dir() == tmp_path / "R2R_VLNCE_v1-3_preprocessed"
