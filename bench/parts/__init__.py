"""Generated development parts for the segmentation benchmark (gmsh / OpenCASCADE, bench-only)."""
