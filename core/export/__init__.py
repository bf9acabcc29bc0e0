"""Writers (and readers) of lattice files: the TowerSkel text format and DXF."""
