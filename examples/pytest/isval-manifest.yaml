# Implementations checked by `pytest` (via [tool.isval] in pyproject.toml) and `isval`.
# Paths are relative to this file.  See isval_sym/manifest.py for every field.
implementations:
  - name: disk_polar_c
    spec: specs/uniform_disk_polar.yaml
    c: impls/disk_polar.c            # symbols default to uniform_disk_polar_sample / _pdf
  - name: disk_polar_c_float
    spec: specs/uniform_disk_polar.yaml
    c: impls/disk_polar_f.c          # float32 ABI: const float *u, const float *params, float *x
    precision: float32
  - name: disk_quadrant_sign_c
    spec: specs/uniform_disk_polar.yaml
    c: ../../tests/impls/folds/quadrant_sign.c   # the repository's fold test case, reused
    # a known fold (4th quadrant mirrored onto the 1st): this item passes because it fails so
    expect: {verdict: FAILED, check: coverage}
