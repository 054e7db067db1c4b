"""The Helicopter (Kane's method) and HelicopterNE (Newton–Euler): the seed paper's helicopter,
its variable table, coefficients, plant, Python hooks, ``model.h`` writer, C hooks
(``helicopter.h``, ``dopri5.h``) and documentation sections."""
