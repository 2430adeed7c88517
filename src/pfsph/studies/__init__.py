"""The paper's studies: surface tension (Fig. 1), contact angle on a smooth plate
(Table I, Fig. 2-3), inverse calibration; each runs through :mod:`pfsph.sweep` and
stores its numbers in ``results/<study>.json``."""
