"""The lenses shipped with lenssim (package data): a bare lens name in a scene resolves here."""
