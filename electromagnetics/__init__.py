"""Air gap, magnetic equivalent circuit, eddy currents, supply circuit, magnetic forces (MODEL.md §3). Imports neither Exudyn nor mtb_mbs."""
