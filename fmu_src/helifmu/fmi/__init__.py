"""FMI export: pythonfmu slaves, modelDescription completion, documentation and the build."""
