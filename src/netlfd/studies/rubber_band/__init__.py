"""The rubber-band placement study of NetLfD Sec. V-B: teleoperated demonstrations, WTP-HSMM, reproduction."""
