"""The References: the piecewise-constant reference player, its variable table, Python hooks
(with the reference CSV's reader), ``model.h`` writer, C hooks (``references.h``) and
documentation sections."""
