"""FMI export: the Python models' hooks, the FMU descriptors, the modelDescription writer, documentation and the build."""
