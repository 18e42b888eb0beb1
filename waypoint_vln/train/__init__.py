"""train layer (see DESIGN.md section 5)."""
