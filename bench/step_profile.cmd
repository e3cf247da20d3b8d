// Per-block CPU per step on a dump (bench/step_profile.py; PF_STEPS is replaced by it)
pf_cf := 0; pf_rg := 0; pf_ar := 0; pf_sp := 0; pf_im := 0; pf_mv := 0; pf_jn := 0; pf_wl := 0; pf_t1 := 0; pf_rep := 0; pf_n := 0; pf_nrg := 0
procedure pstep() {
  local c0;
  c0 := clock; compute_forces(); pf_cf += clock - c0;
  if len_max > seg_max or len_min < seg_min or len_end_max > seg_end_max
     or len_mid_min < seg_mid_min then {
    c0 := clock; regrid(); compute_forces(); pf_rg += clock - c0; pf_nrg += 1 };
  c0 := clock; set_area_rates(); pf_ar += clock - c0;
  c0 := clock; solve_pressures(); pf_sp += clock - c0;
  c0 := clock; implicit_response(); pf_im += clock - c0;
  c0 := clock; move_films(); pf_mv += clock - c0;
  c0 := clock; place_junctions(); pf_jn += clock - c0;
  c0 := clock; place_wall_contacts(); pf_wl += clock - c0;
  c0 := clock; check_t1(); pf_t1 += clock - c0;
  t_now += dt; steps += 1; pf_n += 1;
}
pf_c0 := 0
for (pf_k := 1; pf_k <= PF_STEPS; pf_k += 1) {
  pstep();
  if steps % report_every == 0 then {
    pf_c0 := clock; report(); check_guards(); check_steady(); pf_rep += clock - pf_c0 };
}
printf "PROFILE steps %d vertices %d regions %d films %d status %d\n", pf_n, vertex_count, nregions, nfilms, status_code
printf "PROFILE ms_per_step forces %.3f regrid %.3f (%d) rates %.3f pressure_solve_without_implicit %.3f implicit %.3f move %.3f junctions %.3f walls %.3f t1 %.3f report %.3f\n", 1000*pf_cf/pf_n, 1000*pf_rg/pf_n, pf_nrg, 1000*pf_ar/pf_n, 1000*(pf_sp - pf_im)/pf_n, 1000*pf_im/pf_n, 1000*pf_mv/pf_n, 1000*pf_jn/pf_n, 1000*pf_wl/pf_n, 1000*pf_t1/pf_n, 1000*pf_rep/pf_n
quit
