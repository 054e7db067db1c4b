"""The Controller: the flight controller's law (``controller.py``), its variable table, Python
hooks, ``model.h`` writer, C hooks (``controller.h``) and documentation sections."""
