# One folder per service; each is a thin process over the common/ libraries (deflash::service does the bus).
deflash_add_components(scan-acquisition registration segmentation pathfit robot-gateway job-store cell-view)
