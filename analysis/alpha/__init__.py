"""Eq. (8) on the records: the observable (`observable`), the fits and their cache key
(`fitting`), alpha and beta* per observable and window (`observables`), and their report section
and figure (`render`, the only module here that imports matplotlib)."""
