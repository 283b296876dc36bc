"""airhockey_ik: see package.xml for its role."""
