# Cloud-volume PRT and AO/shadow fields arrive with issues 6 and 7 (see volume/README.md);
# nothing is built here yet.
