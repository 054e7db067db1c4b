"""The build (build time only): each FMU's modelDescription (:mod:`.description`), its
documentation pages (:mod:`.docs`), its compilation and packaging (:mod:`.fmu`), and the whole
project's FMUs and SSPs with the command ``build_fmu.py`` (:mod:`.all`). It reads the models'
descriptors (:mod:`helifmu.models`); nothing below imports it."""
