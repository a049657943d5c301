"""Frame layout, brake elements, frame FE (influence coefficients), meshes. Imports neither Exudyn nor mtb_mbs."""
