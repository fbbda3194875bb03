<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="NativeIntegrator" guid="{8c1e3c55-2b7a-4c43-9a57-0d6c3f0b1a02}"
  description="x' = u with u held over the step (native runtime)" author="nstsmc-cosim tests"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="NativeIntegrator"/>
  <ModelVariables>
    <ScalarVariable name="x0" valueReference="0" causality="parameter" variability="fixed" description="initial state">
      <Real start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous" description="rate">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="2" causality="output" variability="continuous" description="state">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="max_substep" valueReference="3" causality="parameter" variability="fixed"
      description="longest RK4 substep [s]">
      <Real start="1.0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
