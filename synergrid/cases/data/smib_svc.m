% smib_svc -- single machine, infinite bus, SVC at the mid bus (synergrid built-in case)
%
% The chapter-4 system of the dissertation (T. Ademoye, WVU), section 4.2 and
% Figure 4.3: the smib network with a firing-angle controlled SVC at bus 2,
% between the transformer and the two parallel lines to the infinite bus.
%
% Sources:
% - network, exciter, governor, PSS, load_con, ibus_con, shc_con, svcm_ctrl:
%   the dissertation's appendix A (seed text lines 3663-3818), unchanged;
% - machine 1: Table 4.1 of the dissertation (seed line 2598; garbled, decoded
%   with the rule of docs/theory.md §0.2, restated in docs/theory.md §3.1
%   and §9.4): x_l = 0.15, r_a = 0.003, x_d = 1.81, x_q = 1.494, x'_d = 0.3,
%   T'do = 8.0 s, H = 4.0 s.  Table 4.1 differs from appendix A in x_q (1.76)
%   and H (3.5); the columns Table 4.1 does not list (x'_q = 0.65, T'qo = 1.0 s,
%   d_o = 1) are appendix A's.  The line and transformer reactances of Table 4.1
%   (x_L1 = 0.93, x_L2 = 0.5, x_T = 0.2) equal appendix A's.
%
% The SVC is described by the dissertation's own matrices, shc_con and
% svcm_ctrl, which PST does not know (PST ignores them; synergrid reads them).
% shc_con column 8 = 1 asks for the SVC in the load-flow solution, at the
% reference voltage of column 2.  The bus table below stays as in appendix A
% (bus 2 a PQ bus); see docs/cases.md for what that means for the operating point.
%
% No sw_con: the chapter-4 disturbance (three-phase fault on line 2-3 at 0.5 s,
% line out at 0.54 s, reclosed at 0.60 s; docs/theory.md §9.1) needs a reclosure.

% Bus data (appendix A).
% number V angle Pg Qg Pl Ql G B type Qmax Qmin
bus = [ ...
1  1.00  0.00  0.9   0.436  0.00  0.00  0.00  0.00  2  99  -99;
2  1.00  0.00  0.00  0.00   0.00  0.00  0.00  0.00  3  99  -99;
3  1.00  0.00  0.00  0.00   00.0  0.00  0.00  0.00  1  99  -99];

% Lines (appendix A; the same reactances as Table 4.1).
% from to r x b tap phase
line = [ ...
1  2  0.00  0.2   0.0  1  0.0;
2  3  0.00  0.93  0.0  1  0.0;
2  3  0.00  0.5   0.0  1  0.0];

% Machine 1 from Table 4.1 (x_q = 1.494, H = 4.0) completed from appendix A;
% machine 2, the infinite bus, from appendix A.
% no bus mva xl ra xd x'd x''d T'do T''do xq x'q x''q T'qo T''qo H d0 d1 bus S(1.0) S(1.2)
mac_con = [ ...
1  1  100  0.15    0.003  1.81  0.3    0.0  8.0  0.0  1.494  0.65  0.0  1.0  0.0  4.0  1  0  1  0  0;
2  3  100  0.0001  0.0    0.0   0.001  0.0  0.0  0.0  0.00   0.00  0.0  0.0  0.0  8.0  0  0  3  0  0];

% Machine 2 is the infinite bus (appendix A).
ibus_con = [0 1];

% Simple static exciter (appendix A; section 4.2 says the generator keeps it).
% type mach TR KA TA TB TC VRmax VRmin KE TE E1 SE1 E2 SE2 KF TF
exc_con = [0 1 0 200 0.015 0 0 15.0 -15.0 0 0 0 0 0 0 0 0];

% Thermal turbine-governor (appendix A).
% type mach wf 1/R Tmax Ts Tc T3 T4 T5
tg_con = [1 1 1 25.0 17.5 0.1 0.5 0.0 1.25 5.0];

% PSS of the comparison study (appendix A; Table 4.2, "PSS Controller" column).
% type mach K Tw T1 T2 T3 T4 Vmax Vmin
pss_con = [1 1 13.775 1.41 .154 .033 .154 .033 .2 -.2];

% Bus 2 load representation (appendix A): constant impedance.
% bus Pconst_P Qconst_P Pconst_I Qconst_I
load_con = [2 0 0 0 0];

% SVC at bus 2 (appendix A): V_ref = 1.00 pu, voltage control on, SVC (not
% STATCOM), no coupling transformer, |X_C| = 1 pu, X_L/X_C = 0.55, in the load
% flow, 220 kV.  Susceptance range (docs/theory.md §3.3, eq. 4.4):
% B from 1/X_C - 1/X_L = -0.818 pu (firing angle pi/2) to 1/X_C = 1.0 pu (pi).
% bus Vref control model xt Xc Xl/Xc LF alpha_crit Cdc Vdc kV turns
shc_con = [2 1.00 1 0 0 1 0.55 1 0 0 0 220 0];

% The SVC's internal PI regulator (appendix A): on, K_p = 20, K_i = 0.3,
% |I_svc| limited to 5 pu.
% no on Kp Ki - - Ilim -
svcm_ctrl = [1 1 20 0.3 0 0 5 0];
