# One folder per service (scan-acquisition, registration, segmentation, pathfit, robot-gateway); each is a
# thin process over the common/ libraries. They arrive with the services issue.
