closed_loop: [['closedloop2_A', 'closedloop2_B'], ['closedloop3_A', 'closedloop3_B']]
type: ['3d', '3d']
name_mot: ['leg1_p', 'leg2_p', 'leg3_p']
