"""agents layer (see DESIGN.md section 5)."""
